# Ablation: no semantic mask. Every cell inside the lens is lifted into the BEV (the paper's
# causal-confusion setting); everything else as configs/cpu.yaml.
model:
  image_size: [256, 160]
  use_mask: false
train:
  steps: 2400
  workers: 2
