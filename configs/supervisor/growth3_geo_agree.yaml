# gap_growth_3.yaml, and the geometric range is left out when it is less than half the network's gap.
# At night and at dusk the mask lifted a zebra crossing in front of the car 8-9 m behind the lead: its
# range (0.3-0.4 m) stopped the car and held it there, the crossing still lifted, while the network read
# the lead 8-15 m ahead (full10 at night, full9 at dusk; BENCHMARKS.md, session 15).
gap_growth_mps: 3.0
geometric_agree_fraction: 0.5
