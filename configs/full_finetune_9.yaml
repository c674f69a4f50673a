# configs/full_finetune_8.yaml with every BatchNorm kept on its loaded running statistics
# (session 13). full6 and full8 (the first shipped checkpoint, every module trained on batches of two
# clips of consecutive frames) both lift a zebra crossing as the lead at junctions, and lose the
# route there; the first shipped network does not. In training, BatchNorm normalised with the statistics
# of those small, correlated batches and moved its running statistics towards them. Here it
# normalises with the first shipped statistics, in training as at inference; its scale and shift still
# train. Only that differs from full8.
model:
  image_size: [256, 160]
  feature_stride: 4
  feature_channels: 64
  sampler: dynamic
  planner_ego_motion: true
train:
  init_from: weights/follownet_cpu_v1.pt
  freeze_bn_stats: true
  steps: 600
  warmup_steps: 50
  eval_every: 600
  checkpoint_every: 50
  gt_mask_steps: 0
  batch_clips: 2
  clip_current: 6
  lr: 0.0003
  mask_pos_weight: 2.5
  speed_augment_std_mps: 1.2
  speed_augment_prob: 0.6
  workers: 2
