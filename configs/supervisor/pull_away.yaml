# The settings the shipped network (runs/full13) was measured with in sessions 28-30, and recorded in its
# file by `release --supervisor-config` then: trail_gate.yaml's settings (the file's in sessions 26-27)
# with the pull-away aids. A car held at rest behind a standing lead lets go once the network's lead
# speed rises on its 1-s line faster than 0.3 m/s^2 (lead_start_mps2), pulls away on the gap law alone
# (pull_away_blend) with that rise fed forward (pull_away_lead_accel), both fading out by
# pull_away_below_mps, and its command rises at most 2.4 m/s^3 below 2 m/s (start_rise_mps3; the
# metric's jerk bar is 2.5). Measured in BENCHMARKS.md, "Pulling away".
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
