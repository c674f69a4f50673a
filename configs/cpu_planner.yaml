# Stage 2 of the first shipped CPU model: the configs/cpu.yaml network, whose planner now also sees the
# ego's odometry speed and yaw rate (without them the plan's first metres, which start at the ego's
# own speed, are not observable: open-loop ADE stayed at 1.6 m). Perception, fusion and the mask
# stay frozen; only the planning head trains, so a step costs one backbone forward per image.
model:
  image_size: [256, 160]
  feature_stride: 4
  feature_channels: 64
  n_history: 3
  sampler: dynamic
  planner_ego_motion: true
train:
  init_from: runs/cpu_v1/checkpoint.pt
  train_only: [plan_in, planner, plan_out, ego_motion_in]
  steps: 800
  warmup_steps: 50
  eval_every: 400
  checkpoint_every: 50
  gt_mask_steps: 0
  batch_clips: 2
  clip_current: 6
  lr: 0.001
  workers: 2
