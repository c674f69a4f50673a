# Stage 2 with counterfactual ego-speed augmentation (model/speed_augment.py): 60 % of the samples
# feed the planner a speed offset by N(0, 1.2 m/s) and a label re-planned for that speed, so the
# plan has to come from the gap and the lead's speed, not from "keep the current speed" (the
# inertia problem that made configs/cpu_planner.yaml fall behind a lead that pulls away).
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
  steps: 1200
  warmup_steps: 50
  eval_every: 400
  checkpoint_every: 50
  gt_mask_steps: 0
  batch_clips: 2
  clip_current: 6
  lr: 0.001
  speed_augment_std_mps: 1.2
  speed_augment_prob: 0.6
  workers: 2
