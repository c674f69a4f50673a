# The e2e supervisor's gap estimate may grow at up to 3 m/s (the default: 1 m/s). The standstill
# latch opens on that capped gap, and a lead pulls away from rest at 3.5-5.5 m/s: after a stray near
# reading stopped the car, the default cap held it 6 s, until the lead was out of reach (full10,
# route seed 0; BENCHMARKS.md, session 14). Measured with runs/full10 on the six routes, the braking,
# right-angle and roundabout runs only (not with the shipped network): not the default.
gap_growth_mps: 3.0
