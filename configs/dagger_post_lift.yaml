# DAgger round 2 with the perception heads frozen (session 6): configs/dagger.yaml without the
# depth and mask heads in train_only. With the supervisor, round 2 (configs/dagger.yaml) lost the
# lead on the route in every seed, and its mask head is the one thing it retrained beyond round 1's
# recipe; this run keeps round 1's recipe (everything after the lifting) on round 2's data.
model:
  image_size: [256, 160]
  feature_stride: 4
  feature_channels: 64
  sampler: dynamic
  planner_ego_motion: true
train:
  init_from: runs/dagger1/checkpoint.pt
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
