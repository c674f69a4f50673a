"""Network costs on this machine, measured side by side in one run (medians).

1. Backbone (EfficientNet + fusion convs) forward+backward per image at the model's resolution,
   fp32 and bf16 autocast.
2. One full training step per encoded image (every head, the losses, the optimiser), on a synthetic
   clip batch shaped like the real loader's (current frames, their histories, velocity partners).
3. BEV pooling: the masked sparse pooling against plain LSS cumsum pooling of all frustum points.

    .venv/bin/python benchmarks/bench_model.py [--config configs/cpu.yaml] [--reps 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from fisheye_follow.camera import default_rig
from fisheye_follow.model.config import load_config
from fisheye_follow.model.geometry import lss_cumsum_pool, masked_voxel_pool
from fisheye_follow.model.losses import follow_loss
from fisheye_follow.model.network import FollowNet


def median_time(fn, reps):
    fn()
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def synthetic_batch(net, n_images, n_samples, n_hist):
    w, h = net.cfg.image_size
    hf, wf = net.feature_size
    g = torch.Generator().manual_seed(0)
    frac = torch.zeros(n_images, hf, wf)
    frac[:, hf // 2 - 3:hf // 2 + 2, wf // 2 - 4:wf // 2 + 4] = 1.0  # a lead-sized blob
    return {
        "images": torch.randint(0, 255, (n_images, 3, h, w), generator=g, dtype=torch.uint8),
        "lead_frac": frac, "depth_bin": torch.randint(-1, net.cfg.depth_bins, (n_images, hf, wf), generator=g),
        "current_idx": torch.arange(n_samples),
        "history_idx": torch.randint(0, n_images, (n_samples, n_hist), generator=g),
        "history_rel": torch.zeros(n_samples, n_hist, 3), "velocity_idx": torch.randint(0, n_images, (n_samples,)),
        "velocity_rel": torch.zeros(n_samples, 3), "lead_poses": torch.zeros(n_samples, n_hist + 1, 3),
        "lead_speed": torch.zeros(n_samples), "waypoints": torch.zeros(n_samples, 10, 2),
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="configs/cpu.yaml")
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args()
    cfg = load_config(args.config)
    torch.manual_seed(0)
    net = FollowNet(cfg.model, default_rig()).train()
    w, h = cfg.model.image_size
    n_img = 12
    x = torch.rand(n_img, 3, h, w)
    print(f"config {args.config}: {w}x{h}, stride {cfg.model.feature_stride}, torch threads {torch.get_num_threads()}")

    def backbone_step(dtype):
        def run():
            net.zero_grad(set_to_none=True)
            with torch.autocast("cpu", dtype=dtype or torch.float32, enabled=dtype is not None):
                y = net.features(x)
            y.float().sum().backward()
        return run

    t_bb = median_time(backbone_step(None), args.reps) / n_img
    t_bb16 = median_time(backbone_step(torch.bfloat16), args.reps) / n_img
    print(f"| backbone fwd+bwd per image, fp32 | {1e3 * t_bb:.1f} ms |")
    print(f"| backbone fwd+bwd per image, bf16 autocast | {1e3 * t_bb16:.1f} ms | ratio bf16/fp32 {t_bb16 / t_bb:.2f} |")

    batch = synthetic_batch(net, n_img, 8, cfg.model.n_history)
    opt = torch.optim.AdamW(net.parameters(), lr=1e-4)

    def train_step(dtype=None):
        def run():
            with torch.autocast("cpu", dtype=dtype or torch.float32, enabled=dtype is not None):
                out, enc = net(batch["images"].float() / 255, batch["lead_frac"] >= 0.5, batch["current_idx"],
                               batch["history_idx"], batch["history_rel"], batch["velocity_idx"],
                               batch["velocity_rel"])
            loss, _ = follow_loss(out, enc, batch, cfg, net.cell_valid)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
        return run

    t_step = median_time(train_step(), args.reps) / n_img
    t_step16 = median_time(train_step(torch.bfloat16), args.reps) / n_img
    print(f"| full training step per encoded image, fp32 | {1e3 * t_step:.1f} ms | ratio to backbone fp32 "
          f"{t_step / t_bb:.2f} |")
    print(f"| full training step per encoded image, bf16 autocast | {1e3 * t_step16:.1f} ms | ratio to backbone "
          f"bf16 {t_step16 / t_bb16:.2f} |")

    # pooling
    hf, wf = net.feature_size
    feats = torch.randn(n_img, cfg.model.feature_channels, hf, wf)
    depth = torch.randn(n_img, cfg.model.depth_bins, hf, wf).softmax(1)
    keep = batch["lead_frac"] >= 0.5
    masked = feats * keep[:, None]
    t_m = median_time(lambda: masked_voxel_pool(masked, depth, keep, net.frustum_index, net.grid), args.reps)
    t_l = median_time(lambda: lss_cumsum_pool(masked, depth, net.frustum_index, net.grid), max(2, args.reps // 2))
    same = torch.allclose(masked_voxel_pool(masked, depth, keep, net.frustum_index, net.grid),
                          lss_cumsum_pool(masked, depth, net.frustum_index, net.grid), atol=1e-4)
    print(f"| BEV pooling of {n_img} images, masked sparse | {1e3 * t_m:.2f} ms |")
    print(f"| BEV pooling of {n_img} images, plain LSS cumsum | {1e3 * t_l:.2f} ms | speed-up {t_l / t_m:.0f}x, "
          f"same result: {same} |")


if __name__ == "__main__":
    main()
