# Measured with runs/full13 (configs/full_finetune_13.yaml, session 25): standstill_hold.yaml's
# settings (full10's, the shipped file's in session 25) with full13's gap calibrated by
# `fisheye-follow calibrate-gap --checkpoint runs/full13/checkpoint.pt --backend onnxruntime
# --onnx out/onnx_full13 --threads 1 --supervisor-config configs/supervisor/standstill_hold.yaml`
# on its six held-out random training scenarios (5,563 steps; mean |network gap - true gap| 0.367 m
# as read, 0.266 m calibrated). On route seed 0 full13 read the gap 0.40 m long at 5-8 m (full10
# 0.28 m), with a scatter of 0.26 m (0.27), and held the car 0.45 m inside d* in cruise.
# Over the whole suite (out/s25_c13, _x) it kept the lead in 32 of 33 runs: route_rain seed 0 hit an
# obstacle out of a turn where the lead's position jumped aside (trail_gate.yaml adds the gate for it).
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
