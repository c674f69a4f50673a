# DAgger round 1: the control's recipe (configs/ablations/dynamic.yaml: everything after the
# lifting retrained, backbone, depth and mask heads frozen) on data/ds_v3 = ds_v1 + the roll-outs
# the first shipped network drove (generate --policy-checkpoint). It starts from the first shipped file rather
# than from the stage-1 run (runs/cpu_v1), so the DAgger chain needs no 90-minute stage 1: the two
# hold the same backbone, depth, mask, BEV, fusion and pose weights (the first shipped stage 2 retrained
# only the planner, which this recipe retrains anyway), the first shipped ones rounded to fp16.
model:
  image_size: [256, 160]
  feature_stride: 4
  feature_channels: 64
  sampler: dynamic
  planner_ego_motion: true
train:
  init_from: weights/follownet_cpu_v1.pt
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
