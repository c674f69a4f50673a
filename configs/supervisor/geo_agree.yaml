# The geometric range is left out when it is less than half of both the network's gap and the gap
# used a step before (the default gap cap).
# At night and at dusk the mask lifted a zebra crossing in front of the car 8-9 m behind the lead, and
# on the day route a pedestrian beside it: that range (0.3-1.4 m) stopped the car while the network read
# the lead 6-15 m ahead (BENCHMARKS.md, sessions 14 and 15).
geometric_agree_fraction: 0.5
