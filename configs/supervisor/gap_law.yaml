# The settings the shipped network (runs/full10) was measured with in sessions 17-18, and recorded in
# its file by `release --supervisor-config`: full10.yaml's three, and two longitudinal aids.
# - full10.yaml: the gap estimate may grow 3 m/s; a geometric range below half of both the network's
#   gap and the last gap used is left out; the geometric range is used only within 5 m.
# - policy_blend 0.5: half of the plan's acceleration is the following policy's gap law on the gap
#   used and the lead's speed (the ego's plus the rate of the network's gap). The plan held the lead's
#   speed but not the gap: on route seed 0 the car was closer than d*(v) in 81% of the steps, and
#   4.1 m behind a lead at 3.5 m/s (d* 5.75 m) in brake_3.5; its speed swung after every stop.
# - lead_brake_mps2 2.0, lead_standing_mps 0.5, lead_stop_margin_m 4.5, lead_stop_room_share 0.5: a
#   lead whose network speed falls faster than 2 m/s^2, or reads below 0.5 m/s, is stopped behind
#   with 4.5 m to spare (the expert's rule, on estimates), braking over at least half the way to
#   where it will stand: the plan began braking 0.7 s after a lead braking from 5 m/s did. Without the
#   share a gap read 2.3 m short at dusk braked the car at -7 m/s^2 and the lead was lost.
# BENCHMARKS.md, "The gap law blended into the plan" (session 17), has the variants and the numbers.
# Session 19 shipped trail_steer.yaml: these settings and a lateral aid; session 20 trail_hold.yaml, with
# a hold on the braking test too. A --supervisor-config file sets its fields over the file's own
# settings, so the last four lines turn those off: this file gives session 17's settings on any release.
gap_growth_mps: 3.0
geometric_agree_fraction: 0.5
geometric_max_m: 5.0
policy_blend: 0.5
lead_brake_mps2: 2.0
lead_standing_mps: 0.5
lead_stop_margin_m: 4.5
lead_stop_room_share: 0.5
trail_blend: 0.0
geometric_max_bearing_deg: 0.0
trail_agree_deg: 0.0
lead_brake_hold_s: 0.0
# session 21's gap feedback off, so this file gives its session's settings on the newer release too
gap_integral_gain: 0.0
gap_on_trail: false
stop_taper_per_s: 0.0
# session 22's stops with the whole margin off, likewise
lead_steady_lateral_m: 0.0
lead_slowing_mps2: 0.0
# session 23's standstill hold and pulling away off, likewise
standstill_hold_gap_m: 0.0
pull_away_below_mps: 0.0
