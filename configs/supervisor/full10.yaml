# The settings the shipped network (runs/full10, released in session 16) was measured with, and
# recorded in its file by `release --supervisor-config`:
# - the gap estimate may grow 3 m/s (gap_growth_3.yaml): a stray near range stopped it on the day route;
# - a geometric range below half of both the network's gap and the last gap used is left out
#   (geo_agree.yaml): the zebra crossing lifted at night;
# - the geometric range is used only within 5 m: between feature rows 5.7 and 10.3 m ahead of a
#   lead at 6-7.5 m it jumped a row back and forth, and its rate braked the car in one step of
#   five (route UJ 109/km, 24.6/km within 5 m); within 5 m the rows are 1.8 m apart or closer.
# Not for the first shipped network (weights/follownet_cpu_v1.pt), which reads a close lead metres
# too far: with the faster gap cap it ran into the lead on the rain and night routes.
gap_growth_mps: 3.0
geometric_agree_fraction: 0.5
geometric_max_m: 5.0
