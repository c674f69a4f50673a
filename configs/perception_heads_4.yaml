# Perception heads on angled and far leads (session 9): the depth and mask heads retrained, on the
# frozen backbone, with everything after the lifting frozen too, so the result is the shipped
# network with new heads (and, as every DAgger round since the first shipped one kept the same backbone
# and heads, the heads fit runs/stops1-3 as well).
# Data: data/ds_v9 = ds_v7 + 48 junction-stop episodes with gap DART (ids 1300-1347, --gap-offset-std 5)
# + 60 with gap DART and late-start DART (ids 1350-1409, --start-delay 4): the expert lags, and
# the lead turns away to gaps and bearings where the first shipped mask head keeps no cell.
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
