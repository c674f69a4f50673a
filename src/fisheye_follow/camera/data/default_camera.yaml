# The project's default front fisheye camera. Derivation: fisheye_follow/camera/default.py.
calibration: default_calib_results.txt   # OCamCalib format, 1920x1080
max_incidence_deg: 109.0                 # lens circle: the image corners beyond it are black
mount:                                   # ISO 8855 vehicle frame, rear-axle centre on the ground
  x_m: 3.55
  y_m: 0.0
  z_m: 0.80
  roll_deg: 0.0
  pitch_deg: 10.0                        # positive = looking down
  yaw_deg: 0.0
