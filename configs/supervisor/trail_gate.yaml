# The settings the shipped network (runs/full13, configs/full_finetune_13.yaml) was measured with in
# sessions 26-27, and recorded in its file by `release --supervisor-config`: full13_calibrated.yaml's
# settings (full10's standstill_hold.yaml with full13's gap calibrated) and the trail gate. Session 28
# released the file again with pull_away.yaml (these settings and the pull-away aids).
# - trail_gate_m 1.5: a lead position 1.5 m or more from where the trail's line fit puts the lead now is
#   left out of the trail (for up to trail_gate_reset_s, 1 s; then the trail starts again from it). With
#   full13_calibrated.yaml, out of a right turn on route_rain seed 0 (81 s) the network's pose and the
#   mask's largest blob read the lead 3-5 m to the left of where it was for 0.7 s; the trail took those
#   positions in, the car steered to the limit one way and then the other, drove in circles and hit
#   obstacle 248 (lost at 0.46 km). With the gate it drove the route (10 positions left out), and route
#   seed 0 gave the same metrics to the last digit (none left out). BENCHMARKS.md, "full13 measured,
#   and a gate on the lead's trail" (session 25).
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
