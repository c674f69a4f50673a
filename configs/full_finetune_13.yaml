# A longer DAgger round on more aggregated data (started in session 24, finished and measured in
# session 25: BENCHMARKS.md, "full13 measured, and a gate on the lead's trail"; shipped in session
# 26 with configs/supervisor/trail_gate.yaml, "full13 released"). full12
# (configs/full_finetune_12.yaml) held full10's open-loop errors but its gap scattered more from
# frame to frame, and the car jerked more. data/ds_v16 is data/ds_v15 (linked, 39,871
# frames) plus 200 random scenarios the expert drove (ids 3000-3199, 30,000 frames, a tenth of them
# the test split): 69,871 frames. full12's recipe, twice the steps, from full10
# (weights/follownet_full10.pt, the network shipped in sessions 16-25).
model:
  image_size: [256, 160]
  feature_stride: 4
  feature_channels: 64
  sampler: dynamic
  planner_ego_motion: true
train:
  init_from: weights/follownet_full10.pt
  freeze_bn_stats: true
  steps: 1000
  warmup_steps: 50
  eval_every: 500
  checkpoint_every: 50
  gt_mask_steps: 0
  batch_clips: 2
  clip_current: 6
  lr: 0.0001
  mask_pos_weight: 2.5
  speed_augment_std_mps: 1.2
  speed_augment_prob: 0.6
  workers: 2
