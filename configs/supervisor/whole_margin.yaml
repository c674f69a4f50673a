# The settings the shipped network (runs/full10) was measured with in session 22, and recorded in
# its file by `release --supervisor-config`: gap_feedback.yaml's (session 21) and stops behind the
# lead with the whole margin.
# - gap_feedback.yaml: the car steers on the lead's trail and keeps the gap by feedback; that file's
#   comments (and those it names) say why.
# - lead_steady_lateral_m 0.3: the stop-behind rule's room share (half the way to where the lead
#   will stand) applies only while the network's lateral lead position scatters more than 0.3 m
#   (over 0.5 s); a lead whose pose holds still is stopped behind with the whole 4.5 m margin.
#   Braking from 3.5 and 5 m/s, the car stood 1.91 / 1.68 m behind the lead with the share always
#   on, 3.13 / 2.50 m with this (seeds 0-2).
# - lead_slowing_mps2 0.8: a second test of a braking lead, on a line over 1 s through its network
#   speed. A lead that slows gently to a stop (1.2 m/s^2 at the route's stops) hardly ever crossed
#   lead_brake_mps2 on the 0.4 s line, and the car stood 1.9 m behind it (d* 4 m); with both
#   changes, 3.3-4.3 m (route seed 0). Route avg e_long 0.41 m (0.48), but 23.6 jerk events/km (15.5).
# Measured and left out (BENCHMARKS.md, "Stops with the whole margin", session 22): waiving the
# hold while the network's gap closes fast (PBD 3.28 / 2.83 m, but the dusk route lost at 1.22 km)
# and a braking distance of at least half the way to 2 m short of the lead inside the margin (30 jerk
# events on route seed 0 against 31, avg e_long 0.45 m against 0.40).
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
# session 23's standstill hold and pulling away off, so this file gives its session's settings on the newer release too
standstill_hold_gap_m: 0.0
pull_away_below_mps: 0.0
