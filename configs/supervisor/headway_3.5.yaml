# The e2e supervisor with its headway floor 1.5 m higher: it brakes back to 3.5 m + 0.5 s x speed
# (the default: 2.0 m + 0.5 s x speed). Measured with the shipped network (BENCHMARKS.md, session 11):
# no collision in the six braking runs (PBD 2.30 / 2.11 m), but the route is lost at its first
# intersection.
headway_gap_m: 3.5
