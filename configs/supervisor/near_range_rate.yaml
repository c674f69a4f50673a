# The settings the shipped network (runs/full13) is measured with since session 32, and recorded in its
# file by `release --supervisor-config`: comfort_release.yaml's settings (session 31) with the geometric
# range's rate fitted only to readings nearer than geometric_max_m (range_rate_near_only). A lead 4.9-6.3 m
# ahead sits where the mask's lowest edge flickers between the feature rows that meet the road at 5.72 and
# 3.95 m; the rate's line through those readings read 1.3-2.3 m/s of closing for a steady gap
# (route_dusk seed 0 at 242 s, right_angle seed 0 at 12.2 s) and 5.4 m/s for 2 (accel_0_20 seed 0 at
# 11.0 s), and the time-to-collision rule braked the car. Measured in BENCHMARKS.md,
# "near_range_rate.yaml shipped (session 32)".
gap_growth_mps: 3.0
geometric_agree_fraction: 0.5
geometric_max_m: 5.0
policy_blend: 0.75
lead_brake_mps2: 2.0
lead_standing_mps: 0.5
lead_stop_margin_m: 4.5
lead_stop_room_share: 0.5
trail_blend: 1.0
trail_agree_deg: 2.0
geometric_max_bearing_deg: 10.0
lead_brake_hold_s: 0.15
gap_integral_gain: 0.03
gap_on_trail: true
stop_taper_per_s: 2.0
lead_steady_lateral_m: 0.3
lead_slowing_mps2: 0.8
standstill_hold_gap_m: 5.0
pull_away_below_mps: 2.0
net_gap_scale: 1.0165
net_gap_offset_m: -0.3982
trail_gate_m: 1.5
pull_away_blend: 1.0
pull_away_lead_accel: true
lead_start_mps2: 0.3
start_rise_mps3: 2.4
speed_warmup: true
lead_hard_brake_mps2: 3.0
comfort_jerk_mps3: 2.4
lead_rise_ff_mps2: 0.7
lead_hard_brake_closing_mps: 0.5
comfort_release_mps3: 10.0
range_rate_near_only: true
