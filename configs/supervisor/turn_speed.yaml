# engine_history.yaml (the settings shipped in session 42) with the turn rule (session 43; measured, not
# shipped): while the network reads the lead turned more than 15 degrees from the car's heading, the policy
# blend takes the lead's speed as the slower of the ego's plus the rate of the network's gap and the network's
# own. Coming out of the route's first right-angle turn the network read the lead's range 0.7-1.6 m long, the
# gap used grew while the true one shrank, and the car came 1.74 m inside d* (route seed 0, 80-83 s). Seeds
# 0-2: the route's max e_long 1.51 m against 1.60 (seed 0 1.50 against 1.88), its avg 0.213 against 0.208;
# the roundabout 0.30 / 0.81 against 0.22 / 0.68, the right angle 0.32 / 0.74 against 0.29 / 0.84.
# BENCHMARKS.md, "The lead's speed in a turn".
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
trail_smooth_m: 3.0
lift_blob: tracked
net_gap_scale: 0.9779
net_gap_offset_m: 0.1168
turn_net_speed_yaw_deg: 15.0
