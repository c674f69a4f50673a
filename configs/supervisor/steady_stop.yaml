# Measured in session 18, not shipped: gap_law.yaml with three quarters of the plan's acceleration
# replaced by the gap law, and the stop-behind rule's room share kept only while the network's
# lateral lead position scatters (a standard deviation over 0.5 s above 0.3 m). Braking from 3.5 and
# 5 m/s (seeds 0-2): PBD 3.24 / 3.07 m, max e_long 1.49 / 1.77 m (gap_law.yaml: 1.73 / 1.82 m and
# 2.69 / 2.75 m). But the dusk route was lost: seed 0 at 1.23 km with a collision (out of its last
# right-angle turn the network misreads a parked car as the lead for seconds, and any firmer braking
# there ends badly), seed 1 at its first stop (0.39 km, the lost-close latch held the car for good).
# BENCHMARKS.md, "Firmer stops tried again" (session 18), has the variants and the traces.
gap_growth_mps: 3.0
geometric_agree_fraction: 0.5
geometric_max_m: 5.0
policy_blend: 0.75
lead_brake_mps2: 2.0
lead_standing_mps: 0.5
lead_stop_margin_m: 4.5
lead_stop_room_share: 0.5
lead_steady_lateral_m: 0.3
trail_blend: 0.0  # session 18's variant on either release (see gap_law.yaml)
geometric_max_bearing_deg: 0.0
trail_agree_deg: 0.0
lead_brake_hold_s: 0.0
# session 21's gap feedback off, so this file gives its session's settings on the newer release too
gap_integral_gain: 0.0
gap_on_trail: false
stop_taper_per_s: 0.0
# session 22's slower braking test off, likewise
lead_slowing_mps2: 0.0
# session 23's standstill hold and pulling away off, likewise
standstill_hold_gap_m: 0.0
pull_away_below_mps: 0.0
