# Sized for a 2-core CPU: trains within 90 minutes on the default dataset (see BENCHMARKS.md).
model:
  image_size: [256, 160]
  feature_stride: 4
  feature_channels: 64
  n_history: 3
  sampler: dynamic
train:
  steps: 2200
  eval_every: 400
  checkpoint_every: 100
  gt_mask_steps: 700
  gt_mask_fade_steps: 0  # the first shipped run switched at once (step-800 mask IoU 0.80)
  batch_clips: 2
  clip_current: 6
  lr: 0.001
  workers: 2
