# A candidate for the network with the refitted velocity head (runs/vel8, session 34; not shipped):
# near_range_rate.yaml with both braking tests at 3.5 m/s^2 instead of 2 and 3. The refitted head reads
# a lead's braking sooner and closer to the truth, and its speed line fell faster than 2 m/s^2 (and 3)
# behind the route's leads slowing at 1.2 m/s^2 into a stop (route seed 0 at 65.40 s): the braking test
# stopped the car 4.5 m behind where it took the lead to stand and braked it at -7 m/s^2. Replayed on
# the traces of route seed 0 and brake_5 seed 0, 3.5 fires on none of the route's steps and behind the
# lead braking from 5 m/s at 15.60 s (the shipped head with 2 and 3: 15.55 and 15.65 s).
# Measured on the route and braking only: BENCHMARKS.md, "A velocity head on more frames (session 34)".
gap_growth_mps: 3.0
geometric_agree_fraction: 0.5
geometric_max_m: 5.0
policy_blend: 0.75
lead_brake_mps2: 3.5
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
lead_hard_brake_mps2: 3.5
comfort_jerk_mps3: 2.4
lead_rise_ff_mps2: 0.7
lead_hard_brake_closing_mps: 0.5
comfort_release_mps3: 10.0
range_rate_near_only: true
