# The settings the shipped network (runs/full10) was measured with in session 19, and recorded in
# its file by `release --supervisor-config` then: gap_law.yaml's (session 17) and a lateral aid.
# Session 20 shipped trail_hold.yaml (these and lead_brake_hold_s 0.15); the last line turns the hold
# off, so this file gives session 19's settings on either release.
# - gap_law.yaml: the gap estimate may grow 3 m/s; a geometric range below half of both the network's
#   gap and the last gap used is left out; the geometric range is used only within 5 m; half of the
#   plan's acceleration is the following policy's gap law; a lead whose network speed falls faster
#   than 2 m/s^2, or reads below 0.5 m/s, is stopped behind with 4.5 m to spare, braking over at least
#   half the way. That file's comments say why.
# - trail_blend 1.0: the car steers on the lead's trail, not on the plan's path. The plan runs
#   parallel to the lead's path and cuts the turns: up to 1.7 m inside the roundabout (avg e_lat 0.58 m
#   over seeds 0-2, against 0.07-0.08 m on the trail). The trail keeps the lead's positions in the
#   odometry frame: the network's distance, on the network's bearing within 5 degrees of the axis,
#   the mask's beyond 10 degrees (trail_mask_bearing_deg, its default) and a mix between.
# - trail_agree_deg 2.0: near the axis, a position whose mask bearing differs from the network's by
#   more than 2 degrees is left out of the trail. In narrow (seed 0) the network read the lead 0.45 m
#   to the side and 1.5 m short for half a second beside the parked obstacles; the trail kept the
#   bump, and the car steered into it some 2 s later and hit an obstacle (no hit in 3 seeds with the
#   gate). On the mask's bearing alone all three narrow runs hit one: its blob took in the obstacles.
# - geometric_max_bearing_deg 10.0: the geometric range only for a mask within 10 degrees of the
#   axis. Seen 27-28 degrees off it, the base nearest the car is the lead's corner: it read 4.1 m for
#   a gap of 6.5-6.9 m in the roundabout and braked the car, now on the lead's path, behind it.
# BENCHMARKS.md, "Steering on the lead's trail" (session 19), has the variants and the numbers.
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
