# gap_growth_3.yaml and geo_agree.yaml together: for a network that reads a close lead right (runs/full10
# reads a lead standing 1.8 m ahead as 1.9-2.0 m). gap_growth_3 let the car go on after a stray near
# range stopped it on the day route; the agreement check keeps the zebra crossing at night from
# stopping it at all. Not for the first shipped network, which reads a close lead metres too far: with the
# faster gap cap it ran into the lead on the rain and night routes (BENCHMARKS.md, session 15).
gap_growth_mps: 3.0
geometric_agree_fraction: 0.5
