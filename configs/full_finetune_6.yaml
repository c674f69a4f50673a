# The whole network fine-tuned (session 10): the first shipped checkpoint, every module trained, on
# data/ds_v10 (ds_v7's DAgger data + the junction-stop, gap-DART and late-start episodes of
# session 9). configs/perception_heads_5.yaml retrained the depth and mask heads alone on the
# frozen backbone: recall of angled and far leads rose, but its mask also lifted a zebra crossing
# and a dark vehicle, and precision of far leads fell 0.69 -> 0.45. Here the backbone may learn
# what separates them, everything after the lifting follows the new mask, the learning rate is a
# third of stage 2's, and lead cells weigh 2.5 in the mask BCE instead of 5 (for precision).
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
