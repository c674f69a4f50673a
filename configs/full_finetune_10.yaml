# A DAgger round on configs/full_finetune_9.yaml (session 14). full9 drives (generate
# --policy-checkpoint runs/full9/checkpoint.pt), the expert labels every frame and takes over near
# trouble; data/ds_v13 is ds_v12 plus 60 such random episodes and 30 from 5 s before the lead's
# stop at an intersection. full9 loses the route at intersections (seed 2, dusk, night, rain) and
# steers off the lead's path with the lead 10-11 m ahead (seed 0); its own roll-outs hold those
# states. The recipe is full9's (every module trains, BatchNorm statistics stay as loaded), started
# from full9.
model:
  image_size: [256, 160]
  feature_stride: 4
  feature_channels: 64
  sampler: dynamic
  planner_ego_motion: true
train:
  init_from: runs/full9/checkpoint.pt
  freeze_bn_stats: true
  steps: 600
  warmup_steps: 50
  eval_every: 600
  checkpoint_every: 50
  gt_mask_steps: 0
  batch_clips: 2
  clip_current: 6
  lr: 0.0003
  mask_pos_weight: 2.5
  speed_augment_std_mps: 1.2
  speed_augment_prob: 0.6
  workers: 2
