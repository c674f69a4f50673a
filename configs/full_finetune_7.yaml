# DAgger on the whole-network fine-tune (session 10): runs/full6 (configs/full_finetune_6.yaml)
# drove data/ds_v11's 60 new junction-stop episodes (ids 1450-1509, the expert labelling and
# taking over), and the same recipe goes on from runs/full6 on ds_v11 = ds_v10 + those. In closed
# loop runs/full6's mask lifted the zebra crossing once the lead had driven on across the junction,
# and then a parked van (route, all three seeds lost at 0.37-0.40 km); its own roll-outs hold
# those views, with the ground-truth mask as the label.
model:
  image_size: [256, 160]
  feature_stride: 4
  feature_channels: 64
  sampler: dynamic
  planner_ego_motion: true
train:
  init_from: runs/full6/checkpoint.pt
  steps: 400
  warmup_steps: 30
  eval_every: 400
  checkpoint_every: 50
  gt_mask_steps: 0
  batch_clips: 2
  clip_current: 6
  lr: 0.0003
  mask_pos_weight: 2.5
  speed_augment_std_mps: 1.2
  speed_augment_prob: 0.6
  workers: 2
