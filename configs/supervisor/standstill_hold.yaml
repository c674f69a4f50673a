# The settings runs/full10 (shipped in sessions 16-25, weights/follownet_full10.pt) was measured
# with in sessions 23-25, and recorded in its file by `release --supervisor-config`:
# whole_margin.yaml's (session 22), with the car held at rest behind a standing lead and pulling
# away on the network's lead speed.
# - whole_margin.yaml: the car steers on the lead's trail, keeps the gap by feedback and stops behind
#   a lead whose pose holds still with the whole 4.5 m margin; that file's comments (and those it
#   names) say why.
# - standstill_hold_gap_m 5.0: below 0.3 m/s, within 5 m (the gap used, averaged over 0.5 s) of a lead
#   whose network speed averages below lead_standing_mps (0.5 m/s), the car brakes at 0.3 m/s^2 and
#   no harder unless the gap is below min_gap_m: it stops gently and stays. With whole_margin.yaml the
#   standing car crept 0.5 m towards the lead in two moves, and each stop at the end of one was a
#   jerk event (route seed 0: 31 jerk events, 27 with the hold).
# - pull_away_below_mps 2.0: once the hold has held the car, and until it is 2 m/s fast, the gap law
#   takes the lead's speed as the faster of the network's own and the ego's plus the rate of the
#   network's gap: the car pulls away when the network reads the lead moving, not a second later
#   when the gap has grown (accel_0_20 max e_long 5.02 m, 4.64 m with both; route seed 0 max e_long
#   2.43 m, 2.02 m; 24 jerk events).
# Measured and left out (BENCHMARKS.md, "A standstill hold, and pulling away", session 23):
# blend_net_speed_share 0.25 or 0.5 (route seed 0: 21-23 jerk events, but avg e_long 0.41-0.46 m and
# accel_0_20 max e_long 4.79 m).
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
