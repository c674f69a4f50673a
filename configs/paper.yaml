# Sized for one GPU (the paper's setting: H/4 features, 3 history frames, dynamic sampling).
model:
  image_size: [640, 352]
  feature_stride: 4
  feature_channels: 96
  depth_bins: 64
  depth_step_m: 0.4
  bev_channels: 48
  frame_embedding: 384
  fusion_hidden: 384
  n_history: 3
  sampler: dynamic
train:
  steps: 30000
  batch_clips: 8
  clip_current: 8
  lr: 0.0005
  warmup_steps: 1000
  workers: 8
  amp: auto
  gt_mask_steps: 4000
  checkpoint_every: 1000
  eval_every: 2000
