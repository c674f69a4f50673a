# The multi-stage baseline's first stage: lead pose and speed from images, no planning head.
# Its explicit outputs feed a separately trained planner (see fisheye_follow.agents).
model:
  image_size: [256, 160]
  perception_only: true
train:
  steps: 2400
  workers: 2
  lambda_w: 0.0
