"""The lead's range as the streaming engine reads it against the training path, open loop on recorded frames.

For each held-out episode the recorded frames are fed to a ``StreamingEngine`` (PyTorch, the blob filter
``--lift-blob``), which picks the history with its sampler on the network's own lead estimates, as it does
in closed loop; beside it the same frames go the training path (``fit-pose-head``'s states: the sampler
on the labelled positions with the training noise). Printed: the current frame's range error (rear axle
to the lead's rear axle; the network's minus the label's) over the frames with the lead in view after the
first ``--skip`` frames, mean and mean |error|, for both paths, overall and by range. A third column
runs the training path's GRU on the history the engine picked (``fit-pose-head --history engine``'s
states): where it equals the engine's, the history alone makes the difference. Last, how many frames
back the history reaches on average on each path.

    .venv/bin/python benchmarks/engine_pose_bias.py --checkpoint src/fisheye_follow/model/data/follownet_cpu.pt \\
        --data data/ds_pose --episodes 12
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

RANGE_BINS_M = ((0.0, 8.0), (8.0, 10.0), (10.0, 12.0), (12.0, 1e9))


def episode_errors(net, engine, path, lift_blob: str, skip: int) -> np.ndarray:
    """``(F, 6)``: true range, the range error of the engine, of the training path and of the training path on
    the engine's history (m), and the mean age of the history (frames) on the training path and the engine's,
    per frame kept."""
    from fisheye_follow.data.episode_store import EpisodeReader
    from fisheye_follow.model.pose_head_fit import episode_states
    from fisheye_follow.sim.odometry import relative_pose

    with EpisodeReader(path) as r:
        v = r.vectors()
        n = len(v["t_s"])
        rgb = r.frames(list(range(n)), images=("rgb",))["rgb"]
    states = episode_states(net, path, lift_blob, noise_m=0.2, seed=0, history="labels")
    on_engine = episode_states(net, path, lift_blob, noise_m=0.2, seed=0, history="engine")
    with torch.no_grad():
        train_xy, both_xy = (net.pose_head(torch.from_numpy(s.states[:, -1].astype(np.float32))).numpy()[:, :2]
                             for s in (states, on_engine))
    engine.reset()
    rows = []
    for k in range(n):
        out = engine.step(rgb[k], float(v["t_s"][k]), tuple(v["odom_pose"][k]),
                          (float(v["odom_speed_mps"][k]), float(v["odom_yaw_rate_radps"][k])))
        if out.lead_pose is None or not v["lead_visible_px"][k] or k < skip:
            continue
        true_r = float(np.hypot(*relative_pose(tuple(v["ego_pose_world"][k]), tuple(v["lead_pose_world"][k]))[:2]))
        rows.append((true_r, float(np.hypot(*out.lead_pose[:2])) - true_r, float(np.hypot(*train_xy[k])) - true_r,
                     float(np.hypot(*both_xy[k])) - true_r, float(k - states.history[k].mean()),
                     float(k - np.mean(out.history_ids))))
    return np.array(rows, np.float64).reshape(-1, 6)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--episodes", type=int, default=12, help="the first N test-split episodes")
    ap.add_argument("--lift-blob", default="tracked")
    ap.add_argument("--skip", type=int, default=20, help="frames left out at each episode's start")
    args = ap.parse_args()
    torch.set_num_threads(1)
    from fisheye_follow.data.episode_store import list_episodes, read_episode_meta
    from fisheye_follow.model.train import load_checkpoint
    from fisheye_follow.runtime.engine import StreamingEngine

    net, _ = load_checkpoint(args.checkpoint)
    engine = StreamingEngine(net, lift_blob=args.lift_blob)
    paths = [p for p in list_episodes(args.data) if read_episode_meta(p)["split"] == "test"][:args.episodes]
    a = np.concatenate([episode_errors(net, engine, p, args.lift_blob, args.skip) for p in paths])
    print(f"{args.checkpoint}: {len(paths)} episodes, {len(a)} frames")
    print("| range (m) | frames | engine: mean / mean abs (m) | training path: mean / mean abs (m) | "
          "training path, the engine's history | history age, training path / engine (frames) |")
    print("|---|---|---|---|---|---|")
    for lo, hi in ((0.0, 1e9), *RANGE_BINS_M):
        s = (a[:, 0] >= lo) & (a[:, 0] < hi)
        if s.any():
            label = "all" if hi > 1e8 and lo == 0 else (f">= {lo:g}" if hi > 1e8 else f"{lo:g}-{hi:g}")
            cols = " | ".join(f"{a[s, c].mean():+.3f} / {np.abs(a[s, c]).mean():.3f}" for c in (1, 2, 3))
            print(f"| {label} | {int(s.sum())} | {cols} | {a[s, 4].mean():.1f} / {a[s, 5].mean():.1f} |")


if __name__ == "__main__":
    main()
