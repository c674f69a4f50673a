# Written by `fisheye-follow calibrate-gap --backend onnxruntime --threads 1 --out FILE` on the shipped
# network (session 21) and measured, not shipped: the network's gap reads 0.26 m long on the day route
# and true on the night route, and a calibration on these scenarios (five by day, one at dusk, none at
# night) put the car 0.38 m too far back at night (BENCHMARKS.md, "The gap kept by feedback").
# The network's gap calibrated on 4650 trace steps of random_90001 (seed 0), random_90002 (seed 0),
# random_90003 (seed 0), random_90004 (seed 0), random_90005 (seed 0), random_90006 (seed 0)
# (fisheye-follow calibrate-gap): mean |network gap - true gap| 0.393 m as read, 0.341 m calibrated.
net_gap_scale: 0.9278
net_gap_offset_m: 0.1672
