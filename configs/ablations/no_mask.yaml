# Ablation (fine-tuned): no semantic mask; every cell inside the lens is lifted into the BEV
# (the paper's causal-confusion setting).
#
# The ablation recipe (2 cores cannot train four networks from scratch, 90 min each): start from
# the first shipped stage-1 run (runs/cpu_v1), keep its backbone, depth and mask heads, and retrain
# everything after the lifting (BEV encoder, temporal GRU, pose and velocity heads, planner) with
# the first shipped stage-2 speed augmentation. configs/ablations/dynamic.yaml is the same recipe
# with the shipped inputs: compare each ablation with it, not with the first shipped checkpoint.
model:
  image_size: [256, 160]
  feature_stride: 4
  feature_channels: 64
  use_mask: false
  planner_ego_motion: true
train:
  init_from: runs/cpu_v1/checkpoint.pt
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
