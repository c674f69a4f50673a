# comfort_release.yaml's settings with a jerk-bounded stop taper (stop_taper_jerk_mps3: the car brakes
# into a stop at most sqrt(0.3^2 + 2 * 2 * v) m/s^2, read at the speed 0.35 s ahead, stop_taper_ahead_s's
# default, and no limit holds its release back): the car came to rest on -0.9 to -2.7 m/s^2, an
# uncomfortable jerk event at each stop, and with it at the first stop of route and route_night seed 0
# on less than an event's share. Measured in BENCHMARKS.md, "Releasing the rules' brakes, and a
# jerk-bounded stop (session 30)", and not shipped: on the dusk route (seed 0) the car came to rest in
# the turn where the network read the gap 3-5 m for 8-12 m, stood 2 s while the lead drove off, lost it
# and hit an obstacle.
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
pull_away_blend: 1.0
pull_away_lead_accel: true
lead_start_mps2: 0.3
start_rise_mps3: 2.4
speed_warmup: true
lead_hard_brake_mps2: 3.0
comfort_jerk_mps3: 2.4
lead_rise_ff_mps2: 0.7
lead_hard_brake_closing_mps: 0.5
comfort_release_mps3: 10.0
stop_taper_jerk_mps3: 2.0
