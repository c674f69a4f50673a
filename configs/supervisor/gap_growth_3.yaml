# The e2e supervisor's gap estimate may grow at up to 3 m/s (the default: 1 m/s). The standstill
# latch opens on that capped gap, and a lead pulls away from rest at 3.5-5.5 m/s: after a stray near
# reading stopped the car, the default cap held it 6 s, until the lead was out of reach (full10,
# route seed 0; BENCHMARKS.md, session 14). With runs/full10 it kept all 33 runs of the suite but dusk
# and night. Not with the first shipped network: that one reads a close lead metres too far, the faster
# cap let the gap used climb past the lost-lead limit while its mask faded, and it ran into the lead
# at the first stop on the rain and night routes (0.36 km; session 15). Not the default.
gap_growth_mps: 3.0
