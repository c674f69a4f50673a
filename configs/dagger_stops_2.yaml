# DAgger round 2 on stop windows (session 7): round 1's recipe (everything after the lifting, the
# perception heads frozen, as configs/dagger_post_lift.yaml) started from round 1 (runs/stops1:
# configs/dagger1.yaml on data/ds_v5) and trained on data/ds_v6. Those datasets hold, besides
# ds_v1, episodes recorded from 10 s before the lead's first stop (generate --stop-window 10):
# expert drives, then roll-outs of the first shipped network (round 1) and of round 1 (round 2).
model:
  image_size: [256, 160]
  feature_stride: 4
  feature_channels: 64
  sampler: dynamic
  planner_ego_motion: true
train:
  init_from: runs/stops1/checkpoint.pt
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
