# Ablation: the current frame only (no history frames, and no earlier frame for the velocity head).
model:
  image_size: [256, 160]
  sampler: single
  n_history: 0
  velocity_interval_s: 0.0   # the velocity head sees the current frame only, too
train:
  steps: 2400
  workers: 2
