# vel_head.yaml (the shipped file's settings) with the surge (session 36; measured, not shipped): while
# the network's lead speed rises faster than 2 m/s^2 on its 1-s line, the command rises at up to
# surge_jerk_mps3 (5 m/s^3) instead of the comfort limit's 2.4, until it is back on the one asked. Behind
# the lead speeding up from 10 and 0 km/h at 2.5 m/s^2 the gap law asked +2.4 m/s^2 0.4-0.6 s before the
# command got there: max e_long 1.57 and 2.47 m against 1.75 and 2.76 (seeds 0-2), one jerk event a start;
# the line also passed 2 m/s^2 on the route's pull-aways and at dusk, night and in rain (UJ/km route 3.9
# against 3.4, dusk 7.1 against 4.6). BENCHMARKS.md, "A faster rise behind a surging lead (session 36)".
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
lead_hard_brake_mps2: 4.0
comfort_jerk_mps3: 2.4
lead_rise_ff_mps2: 0.7
lead_hard_brake_closing_mps: 0.5
comfort_release_mps3: 10.0
range_rate_near_only: true
comfort_release_from_mps2: 3.5
lead_hard_brake_steady: true
lead_surge_mps2: 2.0
