# The DAgger round of configs/full_finetune_11.yaml again, on aggregated data (session 24). full11,
# trained on full10's own roll-outs alone, read the lead's speed better but its pose
# worse on expert-driven held-out episodes, and drove the route with twice the jerks. data/ds_v15 is
# data/ds_v14 (linked, 13,112 frames) plus 26,759 frames the expert drove, as the older datasets of
# the chain (gone) held: 40 random scenarios (ids 2500-2539), 60 with far-gap DART (2700-2759; a
# tenth of both the test split), 40 junction stops with gap and late-start DART (2600-2639) and 40
# stop windows (2800-2839). Half full11's learning rate, from full10 again.
model:
  image_size: [256, 160]
  feature_stride: 4
  feature_channels: 64
  sampler: dynamic
  planner_ego_motion: true
train:
  init_from: weights/follownet_full10.pt
  freeze_bn_stats: true
  steps: 500
  warmup_steps: 50
  eval_every: 500
  checkpoint_every: 50
  gt_mask_steps: 0
  batch_clips: 2
  clip_current: 6
  lr: 0.0001
  mask_pos_weight: 2.5
  speed_augment_std_mps: 1.2
  speed_augment_prob: 0.6
  workers: 2
