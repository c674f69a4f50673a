# pose_refit.yaml (the settings shipped in session 41) with the network's gap calibrated again for the pose head
# refitted in session 42 on the streaming engine's own states (fisheye-follow fit-pose-head --history engine,
# then calibrate-gap on the same six random scenarios: true gap = +0.117 m + 0.9779 x network gap, mean |error|
# 0.183 m as read, 0.181 calibrated).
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
