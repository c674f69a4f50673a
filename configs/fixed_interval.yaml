# Ablation: history frames at fixed time offsets (0.5 s apart) instead of dynamic spatial sampling.
model:
  image_size: [256, 160]
  sampler: fixed
  fixed_interval_s: 0.5
train:
  steps: 2400
  workers: 2
