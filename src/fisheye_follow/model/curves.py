"""Training curves from a run's metrics.jsonl: the loss terms and the open-loop test metrics."""

from __future__ import annotations

import json
from pathlib import Path


def plot_curves(run_dir, out_png=None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run = Path(run_dir)
    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines() if line.strip()]
    train = [r for r in rows if "loss" in r]
    evals = [r for r in rows if any(k.startswith("eval_") for k in r)]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), dpi=110)
    for key, label in (("loss", "total"), ("loss_w", "waypoints L1"), ("loss_p", "lead pose"), ("loss_v", "lead speed"),
                       ("loss_d", "depth CE"), ("loss_s", "mask BCE")):
        pts = [(r["step"], r[key]) for r in train if key in r]
        if pts:
            axes[0].plot(*zip(*pts), label=label)
    axes[0].set_yscale("log")
    axes[0].set_xlabel("step")
    axes[0].set_title("training losses")
    axes[0].legend(fontsize=8)
    for key, label in (("eval_ade_m", "waypoint ADE (m)"), ("eval_fde_m", "waypoint FDE (m)"),
                       ("eval_pose_xy_m", "lead position (m)"), ("eval_speed_mps", "lead speed (m/s)"),
                       ("eval_mask_iou", "mask IoU")):
        pts = [(r["step"], r[key]) for r in evals if key in r]
        if pts:
            axes[1].plot(*zip(*pts), "o-", label=label)
    axes[1].set_xlabel("step")
    axes[1].set_title("open loop on the test split")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    out = Path(out_png) if out_png else run / "curves.png"
    fig.savefig(out)
    plt.close(fig)
    return out
