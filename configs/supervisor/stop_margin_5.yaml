# A candidate (session 26, not shipped): trail_gate.yaml's settings, the shipped file's, with
# lead_stop_margin_m 5.0 instead of 4.5. Over the whole suite on the shipped file (out/s26_m50, _x;
# BENCHMARKS.md, "full13 released") it kept all 33 runs without a collision and reached the paper's
# max e_long for braking from 5 m/s (1.97 m against 2.01; PBD 2.77 m against 2.73), at 0.05 m more
# max e_long on the route (2.58 m) and more jerks in narrow (27.8/km against 20.8) and the U-turn;
# the dusk route kept in seeds 0-2 (out/s26_m50_dusk). On a second CPU (an AMD EPYC, session 27) brake_5
# gave 2.10 m and PBD 2.64 with it against 2.11 and 2.63 with trail_gate.yaml (BENCHMARKS.md, "A second
# CPU"): the gain is within what a CPU moves, and it stays a candidate.
gap_growth_mps: 3.0
geometric_agree_fraction: 0.5
geometric_max_m: 5.0
policy_blend: 0.75
lead_brake_mps2: 2.0
lead_standing_mps: 0.5
lead_stop_margin_m: 5.0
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
