# A braking profile for the e2e supervisor: the headway floor at 4.0 m + 0.5 s x speed (the default:
# 2.0 m + 0.5 s x speed). Measured with the first shipped network, seeds 0-2 (BENCHMARKS.md, session 11):
# no collision in the six braking runs, PBD 2.49 / 2.76 m (brake_3.5 / brake_5; default 0.59 / 0.16 m
# with two brake_5 collisions). But the route is driven whole in one seed of three, the turns' lateral
# errors double, and narrow falls behind in every seed: not the default.
headway_gap_m: 4.0
