# pull_away.yaml's settings (the shipped file's in session 28) with session 29's six: the network's lead
# speed is taken as the ego's until the velocity head compares frames its whole 0.5 s apart
# (speed_warmup: at the first frame it read a lead at 4-5 m/s at 0.4-0.6 m/s, and every run began with a
# brake of up to -7 m/s^2); a lead speed falling faster than 3 m/s^2 on its 0.4-s line counts as braking
# without the 0.15-s hold (lead_hard_brake_mps2) while the network's gap shrinks faster than 0.5 m/s
# (lead_hard_brake_closing_mps); a moving car's command changes at most 2.4 m/s^3, the
# expert's limit, except that the gap, the time-to-collision or a hard-braking lead brake it at once
# (comfort_jerk_mps3); and a lead speed rising faster than 0.7 m/s^2 on its 1-s line is fed forward at any
# speed (lead_rise_ff_mps2). Measured in BENCHMARKS.md, "A comfort limit on the command", and not
# shipped: by day it jerked far less (route 3.9 events/km against 12.8) and braked better, but the night
# and dusk routes' max e_long grew to 6.5-6.6 m (seed 0).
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
