# Perception heads, second try (session 9): configs/perception_heads_4.yaml's recipe (the depth and
# mask heads retrained on the first shipped network, everything else frozen) on data/ds_v10 = ds_v9 + 40
# junction-stop episodes with gap DART and a late start of up to 8 s (ids 1410-1449,
# --start-delay 8). In closed loop, runs/heads4's mask lifted the zebra crossing at the stop line
# as the lead once the lead had driven on (the car then stood for good, 1.7 m "behind" it); these
# episodes hold that view, the lead gone, as negatives.
model:
  image_size: [256, 160]
  feature_stride: 4
  feature_channels: 64
  sampler: dynamic
  planner_ego_motion: true
train:
  init_from: weights/follownet_cpu_v1.pt
  train_only: [depth_head, mask_head]
  steps: 1000
  warmup_steps: 50
  eval_every: 1000
  checkpoint_every: 50
  gt_mask_steps: 0
  batch_clips: 2
  clip_current: 6
  lr: 0.001
  speed_augment_std_mps: 1.2
  speed_augment_prob: 0.6
  workers: 2
