# The whole network fine-tuned on far leads (session 13): configs/full_finetune_6.yaml's recipe
# (the first shipped checkpoint, every module trained, lr 3e-4, lead cells weigh 2.5 in the mask BCE),
# on data/ds_v12 = ds_v10 + 100 far-gap DART episodes (`generate --gap-offset-mean`): the expert
# is held about 9 m (60 random scenarios) or 7 m (40 junction stops with late starts) beyond its
# policy's gap. Open loop, the first shipped network and full6 read a lead beyond 12 m 8-9 m off; only
# 3.4 % of ds_v9's training frames had it that far (ds_v12: 10.4 %). Only the data differs from
# full6.
model:
  image_size: [256, 160]
  feature_stride: 4
  feature_channels: 64
  sampler: dynamic
  planner_ego_motion: true
train:
  init_from: weights/follownet_cpu_v1.pt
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
