# The settings measured with the refitted velocity head (runs/vel8, session 34: the shipped weights with the
# head reading the frames 0.1-0.8 s back besides the one 0.5 s back): near_range_rate.yaml with
# - both braking tests later: lead_brake_mps2 3.5 (2) and lead_hard_brake_mps2 4.0 (3). The refitted head
#   reads a braking lead sooner, and its speed falls faster than 2 and 3 m/s^2 behind the route's leads
#   slowing at 1.2 m/s^2 into a stop (route seed 0 at 65.40 s, seed 2 at 65.55 s);
# - lead_hard_brake_steady: the hard test asks for a lead whose pose holds still (route seed 2 at 281 s:
#   a second blob beside the lead, read 1.0 m sideways and 1.9 m nearer, fired it behind a cruising lead);
# - comfort_release_from_mps2 3.5: only a brake of 3.5 m/s^2 or more is released at comfort_release_mps3
#   (the stop-behind rule's gentler brakes into the route's stops relented step by step as the head's
#   reading scattered, each a jerk event at 10 m/s^3).
# Measured in BENCHMARKS.md, "The refitted velocity head shipped (session 35)".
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
