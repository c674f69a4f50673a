# The settings the shipped network (runs/full13) was measured with in session 31, and recorded in its
# file by `release --supervisor-config` then: comfort.yaml's settings (session 29) with a brake a rule set
# released at 10 m/s^3 instead of the comfort limit's 2.4 (comfort_release_mps3), until the command is
# back on the one asked or the car is at rest: with comfort.yaml a brake on a gap misread out of a turn
# at night was released so slowly that the car fell from 3.8 to 1.4 m/s behind a lead at 3.5 and 6.5 m
# behind d* (route_night seed 0). Measured in BENCHMARKS.md, "Releasing the rules' brakes, and a
# jerk-bounded stop (session 30)", and with the latch ended at rest, "comfort_release.yaml shipped
# (session 31)".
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
