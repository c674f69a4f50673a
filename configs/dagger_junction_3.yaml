# DAgger round 3 on junction stops (session 8): round 2's recipe (everything after the lifting, the
# perception heads frozen) started from round 2 (runs/stops2) and trained on data/ds_v7 = ds_v6 +
# 60 roll-outs of runs/stops2 recorded from 5 s before the lead stops at an intersection's stop line,
# then turns (generate --require-tag junction_stop --stop-window 5): the route scenario's stop-then-
# turn, which the earlier data barely held.
model:
  image_size: [256, 160]
  feature_stride: 4
  feature_channels: 64
  sampler: dynamic
  planner_ego_motion: true
train:
  init_from: runs/stops2/checkpoint.pt
  train_only: [bev_reduce, bev_encoder, fusion, pose_head, velocity_head, plan_in, planner, plan_out, ego_motion_in]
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
