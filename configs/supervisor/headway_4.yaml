# The e2e supervisor with its headway floor at 4.0 m + 0.5 s x speed (the default: 2.0 m + 0.5 s x
# speed). Measured with the shipped network (BENCHMARKS.md, session 11): no collision in the six
# braking runs, PBD 2.49 / 2.76 m (brake_3.5 / brake_5); 3.5 m loses the route, 4.0 m was not run there.
headway_gap_m: 4.0
