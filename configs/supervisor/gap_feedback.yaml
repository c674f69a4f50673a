# The settings the shipped network (runs/full10) was measured with in session 21, and recorded in
# its file by `release --supervisor-config` then: trail_hold.yaml's (session 20) and the gap kept by
# feedback on the gap along the lead's path. Session 22 shipped whole_margin.yaml; the last lines
# turn its two changes off, so this file gives session 21's settings on either release.
# - trail_hold.yaml: the car steers on the lead's trail, the stop-behind rule holds back brake
#   pulses; that file's comments (and those it names) say why.
# - policy_blend 0.75 (0.5 before): three quarters of the plan's acceleration is the gap law's.
# - gap_integral_gain 0.03: integral gap feedback. The plan asks for a little acceleration at a
#   steady gap, and the proportional blend balanced it 0.19 m inside d* on the car's own reading
#   (route seed 0, the lead cruising); with the integral, 0.06 m beyond it.
# - gap_on_trail: the network's distance stretched along the lead's trail (arc over chord). The
#   metric's gap runs along the lead's path: in the roundabout it was 7.5 m while the straight line
#   the car held at d* was 6.3 m; stretched, the gap there stays within 0.3 m of d*.
# - stop_taper_per_s 2.0: braking into a stop at most 0.3 + 2 v m/s^2 where the gap leaves room
#   for it. At rest the car's deceleration drops to 0 at once, and the -3.5 to -4 m/s^2 it stopped
#   on were an uncomfortable jerk event at every stop.
# Measured and left out (BENCHMARKS.md, "The gap kept by feedback", session 21): the gap
# calibration of gap_calibration.yaml (the network's gap reads 0.26 m long by day and true at
# night: the car followed 0.38 m too far on the night route) and start_rise_mps3 2.5 (max e_long
# from 0 to 20 km/h 6.26 m against 5.20 m without it).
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
# session 22's stops with the whole margin off
lead_steady_lateral_m: 0.0
lead_slowing_mps2: 0.0
# session 23's standstill hold and pulling away off, likewise
standstill_hold_gap_m: 0.0
pull_away_below_mps: 0.0
