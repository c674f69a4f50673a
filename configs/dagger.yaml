# DAgger round 2 (session 6): data/ds_v4 = ds_v1 + two rounds of DAgger roll-outs (data/dagger.py:
# the network drives, the expert labels every frame and takes over near trouble), round 1 driven by
# the first shipped network, round 2 by the round-1 network (runs/dagger1: configs/ablations/dynamic.yaml
# trained on data/ds_v3 = ds_v1 + round 1).
#
# Warm start from round 1; the stage-1 backbone stays frozen, but the depth and mask heads train too
# (1x1 and 3x3 convolutions on the frozen features, so cheap): on the round-1 roll-outs, with the
# lead closer than the expert ever drove, the frozen mask head's loss averaged 0.055 with spikes to
# 0.36 (the control on ds_v1: 0.026, at most 0.057).
model:
  image_size: [256, 160]
  feature_stride: 4
  feature_channels: 64
  sampler: dynamic
  planner_ego_motion: true
train:
  init_from: runs/dagger1/checkpoint.pt
  train_only: [depth_head, mask_head, bev_reduce, bev_encoder, fusion, pose_head, velocity_head, plan_in, planner, plan_out, ego_motion_in]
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
