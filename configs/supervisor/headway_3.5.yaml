# The e2e supervisor with its headway floor at 3.5 m + 0.5 s x speed (the default: 2.0 m + 0.5 s x
# speed). Measured with the first shipped network (BENCHMARKS.md, session 11): no collision in the six
# braking runs (PBD 2.30 / 2.11 m), but route seeds 0-1 are lost at the first intersection and the
# night route hits the lead.
headway_gap_m: 3.5
