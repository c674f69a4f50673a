# Stage 3 of the first shipped CPU model: everything after the lifting (BEV reduction and encoder,
# temporal fusion, pose/velocity heads, planner) fine-tuned on data/ds_v2 = data/ds_v1 plus 12,000
# frames of gap DART (`fisheye-follow generate --gap-offset-std 3 --quiet-gap 2`: the perturbed
# expert drifts to short and long gaps, every frame labelled with the clean plan that recovers the
# policy's gap). Stage 2 (configs/cpu_planner_aug.yaml) followed the route but drifted 4-5 m too
# close and hit a braking lead: it had hardly seen a short gap. Backbone, depth and mask frozen.
model:
  image_size: [256, 160]
  feature_stride: 4
  feature_channels: 64
  n_history: 3
  sampler: dynamic
  planner_ego_motion: true
train:
  init_from: runs/cpu_v1_planner_aug/checkpoint.pt
  train_only: [bev_reduce, bev_encoder, fusion, pose_head, velocity_head, plan_in, planner, plan_out, ego_motion_in]
  steps: 1500
  warmup_steps: 50
  eval_every: 500
  checkpoint_every: 50
  gt_mask_steps: 0
  batch_clips: 2
  clip_current: 6
  lr: 0.0005
  speed_augment_std_mps: 1.2
  speed_augment_prob: 0.6
  workers: 2
