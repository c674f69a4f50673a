# A DAgger round on the network shipped in sessions 16-25 (session 24). That file (runs/full10's
# weights, fp16; weights/follownet_full10.pt) drives (generate --policy-checkpoint), the expert
# labels every frame and takes over near trouble; data/ds_v14 holds only the new episodes: 60
# random scenarios (ids 2000-2059, a tenth of them the test split) and 30 from 5 s before the lead's
# stop at an intersection (ids 2200-2229). The older datasets are gone, so the recipe is full10's
# with a smaller learning rate and fewer steps, to move the network less far from what it knew.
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
  lr: 0.0002
  mask_pos_weight: 2.5
  speed_augment_std_mps: 1.2
  speed_augment_prob: 0.6
  workers: 2
