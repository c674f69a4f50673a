"""Could the depth head range the lead better than the pose head? Gap estimates against the truth, by scene.

The e2e agent (PyTorch backend, a checkpoint's own supervisor settings) drives each scenario; at every
step where the lead is near the car's axis (true bearing within 10 degrees), 5-9 m ahead (the straight
bumper gap), and its mask keeps at least 5 cells, the script compares with that gap:

- ``net_gap``: the pose head's lead position as a straight bumper gap (what the supervisor calibrates);
- ``used``: the gap the supervisor used (calibrated, along the lead's trail, the geometric range near),
  against the gap along the lead's path (the metric's);
- ``depth_*``: from the depth head's distribution over the kept mask cells, each cell's point at its
  expected depth (``exp``) or its most likely bin (``mode``) along the cell's ray, as a range from the
  ego's rear axle: the median, the 20th percentile or the nearest of them, minus the bumper offset.

Printed: each estimate's bias and mean |error| per scene, then, after one linear calibration fitted to
all the frames (as ``calibrate-gap`` fits the pose head's), the mean |error| and the bias left per
scene: the spread of those biases is what a calibration cannot take out. And the depth head's mean
top-bin probability on the kept cells (how sharp its distribution is).

    .venv/bin/python benchmarks/depth_head_gap.py [--checkpoint C] [--until 40] [--route-until 150]
"""

from __future__ import annotations

import argparse
import collections
import math

import numpy as np

SCENES = ("route:0", "random_93001:0", "random_93002:0", "random_93003:0", "random_93004:0", "random_93005:0",
          "random_93006:0")
ESTIMATES = ("net_gap", "used", "depth_exp_med", "depth_exp_p20", "depth_exp_min", "depth_mode_med",
             "depth_mode_p20")


class _Stop(Exception):
    pass


def drive(agent, scenario: str, seed: int, until_s: float) -> list[dict]:
    """One row per step of ``agent`` driving ``scenario`` until ``until_s``: the truth and the estimates."""
    from fisheye_follow.eval.closed_loop import run_episode
    from fisheye_follow.model.geometry import feature_rays_vehicle
    from fisheye_follow.protocol import EGO_CAR, straight_gap_m
    from fisheye_follow.sim.odometry import relative_pose

    backend = agent.engine.backend
    net = backend.net
    rays, valid = feature_rays_vehicle(net.rig, net.cfg.feature_stride)
    origin = np.asarray(net.rig.mount.position_vehicle_m)
    centres = net.bins.centres()
    last = {}
    encode = backend.encode

    def encode_and_keep(image, keep_filter=None):
        out = encode(image, keep_filter)
        last["p"] = out["depth_logits"].float().softmax(1)[0].numpy()  # (D, Hf, Wf)
        last["keep"] = out["keep"][0].numpy() & valid
        return out

    backend.encode = encode_and_keep
    rows = []

    def record(sim, obs, info):
        if info.t_s > until_s:
            raise _Stop
        out = agent.last_output
        if out is None or out.lead_pose is None or "keep" not in last:
            return
        ego, lead = info.ego, info.lead
        lx, ly, _ = relative_pose(ego.pose, lead.pose)  # the lead's rear axle in the ego frame
        keep = last["keep"]
        row = {"t_s": info.t_s, "gap": info.gap_m, "straight_gap": straight_gap_m(lx, ly),
               "bearing_deg": math.degrees(math.atan2(ly, lx)), "cells": int(keep.sum()),
               "net_gap": straight_gap_m(float(out.lead_pose[0]), float(out.lead_pose[1])), "used": agent.last_gap_m}
        if keep.any():
            p = last["p"][:, keep]  # (D, K)
            for name, depth in (("exp", (centres[:, None] * p).sum(0)), ("mode", centres[p.argmax(0)])):
                pts = origin[None, :2] + rays[keep][:, :2] * depth[:, None]
                r = np.hypot(pts[:, 0], pts[:, 1]) - EGO_CAR.front_bumper_x_m
                row[f"depth_{name}_med"], row[f"depth_{name}_p20"] = float(np.median(r)), float(np.percentile(r, 20))
                row[f"depth_{name}_min"] = float(r.min())
            row["depth_top_p"] = float(p.max(0).mean())
        rows.append(row)

    try:
        run_episode(agent, scenario, seed, frame_callback=record)
    except _Stop:
        pass
    backend.encode = encode
    return rows


def error(row: dict, key: str) -> float:
    truth = row["gap"] if key == "used" else row["straight_gap"]  # the supervisor's gap runs along the trail
    return row[key] - truth


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", default=None, help="default: the shipped network")
    ap.add_argument("--until", type=float, default=40.0, help="drive the random scenes this long (s)")
    ap.add_argument("--route-until", type=float, default=150.0, help="drive the route this long (s)")
    args = ap.parse_args()

    import torch

    from fisheye_follow.agents.e2e import load_e2e_agent
    from fisheye_follow.model.shipped import shipped_checkpoint

    torch.set_num_threads(1)
    agent = load_e2e_agent(args.checkpoint or shipped_checkpoint(), backend="torch")
    by_scene = collections.OrderedDict()
    for spec in SCENES:
        scenario, seed = spec.rsplit(":", 1)
        rows = drive(agent, scenario, int(seed), args.route_until if scenario == "route" else args.until)
        by_scene[spec] = [r for r in rows if r["t_s"] >= 3.0 and r["cells"] >= 5 and abs(r["bearing_deg"]) <= 10.0
                          and 5.0 <= r["straight_gap"] <= 9.0 and r["used"] is not None and "depth_top_p" in r]
    print("bias / mean |error| (m) per scene, frames near the axis 5-9 m behind the lead:")
    print("| scene | frames | depth top-bin p | " + " | ".join(ESTIMATES) + " |")
    print("|---|---|---|" + "---|" * len(ESTIMATES))
    every = [r for rows in by_scene.values() for r in rows]
    for spec, rows in list(by_scene.items()) + [("all", every)]:
        cells = [f"{np.mean([error(r, k) for r in rows]):+.2f} / {np.mean([abs(error(r, k)) for r in rows]):.2f}"
                 for k in ESTIMATES]
        print(f"| {spec} | {len(rows)} | {np.mean([r['depth_top_p'] for r in rows]):.2f} | " + " | ".join(cells) + " |")
    print("\nafter one linear calibration on all the frames: mean |error| (m), and the bias left per scene")
    print("| estimate | mean abs error | " + " | ".join(by_scene) + " |")
    print("|---|---|" + "---|" * len(by_scene))
    for k in ESTIMATES:
        truth = np.array([r[k] - error(r, k) for r in every])
        scale, offset = np.polyfit([r[k] for r in every], truth, 1)
        fit = lambda rows: np.array([scale * r[k] + offset - (r[k] - error(r, k)) for r in rows])  # noqa: E731
        print(f"| {k} | {np.abs(fit(every)).mean():.3f} | " + " | ".join(f"{fit(rows).mean():+.2f}" for rows in by_scene.values()) + " |")


if __name__ == "__main__":
    main()
