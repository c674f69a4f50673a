# The settings the shipped network (runs/full10) was measured with in session 20, and recorded in
# its file by `release --supervisor-config` then: trail_steer.yaml's (session 19) and a hold on the
# stop-behind rule's braking test. Session 21 shipped gap_feedback.yaml; the last lines turn its gap
# feedback off, so this file gives session 20's settings on either release.
# - trail_steer.yaml: gap_law.yaml's longitudinal settings (session 17), the car steering on the
#   lead's trail, the geometric range only within 10 degrees of the car's axis. That file's comments
#   say why.
# - lead_brake_hold_s 0.15: a lead counts as braking only once the line through its network speed
#   has fallen faster than 2 m/s^2 for 0.15 s without a break. The network's speed of a lead cruising
#   at 3.5 m/s scatters by 0.5 m/s (4.44 to 3.46 m/s in 0.3 s on route seed 0 at 77.5 s), the line
#   fired for 1-3 steps at a time, and each firing was a brake pulse of -1.7 to -2.9 m/s^2 and two
#   uncomfortable jerks.
# BENCHMARKS.md, "Brake pulses held back" (session 20), has the numbers.
gap_growth_mps: 3.0
geometric_agree_fraction: 0.5
geometric_max_m: 5.0
policy_blend: 0.5
lead_brake_mps2: 2.0
lead_standing_mps: 0.5
lead_stop_margin_m: 4.5
lead_stop_room_share: 0.5
trail_blend: 1.0
trail_agree_deg: 2.0
geometric_max_bearing_deg: 10.0
lead_brake_hold_s: 0.15
# session 21's gap feedback off
gap_integral_gain: 0.0
gap_on_trail: false
stop_taper_per_s: 0.0
# session 22's stops with the whole margin off, likewise
lead_steady_lateral_m: 0.0
lead_slowing_mps2: 0.0
# session 23's standstill hold and pulling away off, likewise
standstill_hold_gap_m: 0.0
pull_away_below_mps: 0.0
