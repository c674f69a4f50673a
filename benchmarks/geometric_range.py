"""How far off the supervisor's geometric range is, by the lead's distance: the network's mask and the
labelled one, at the feature stride and finer.

    .venv/bin/python benchmarks/geometric_range.py CHECKPOINT DATA [--split test] [--every 2]
        [--ids FIRST LAST] [--sub-stride 2] [--out rows.json]

The e2e supervisor ranges the lead where its lifted mask meets the road
(:func:`~fisheye_follow.agents.mask_range.mask_ground_gap`). Per frame, that range is computed from four
masks and compared with the labelled straight-line gap:

- ``net cells``: the network's binarised mask at the feature stride (what the supervisor uses);
- ``net sub``: the network's mask logits bilinearly upsampled to ``--sub-stride`` pixels, then
  thresholded (:func:`~fisheye_follow.agents.mask_range.upsampled_mask`, the supervisor's
  ``range_substride``: a finer range from the same network);
- ``label cells`` / ``label sub``: the cells that are at least half lead, at those two strides (the
  geometry's own error: lens resolution, the clearance assumed under the lead's lowest edge).

Per gap bin: the median error (range minus label; negative reads the lead nearer), the median
absolute error, the share read more than 1 m short (those brake the car), and the share with no
range at all. Only the backbone and the mask head run.
"""

from __future__ import annotations

import math

import numpy as np
from heldout_masks import mask_frames, network_and_episodes, parser, write_rows

from fisheye_follow.agents.e2e import SupervisorConfig
from fisheye_follow.agents.mask_range import mask_ground_gap, mask_ground_range, upsampled_mask
from fisheye_follow.data.episode_store import episode_id_of
from fisheye_follow.model.train_data import lead_fraction
from fisheye_follow.protocol import straight_gap_m

GAP_BINS_M = (0.0, 3.0, 5.0, 7.0, 9.0, 15.0, math.inf)
VARIANTS = ("net cells", "net sub", "label cells", "label sub")


def frame_rows(net, path, every: int, sub_stride: int, ground: dict[str, np.ndarray]) -> list[dict]:
    w, h = net.cfg.image_size
    hf, wf = net.feature_size
    vec, idx, fr, logits, keep = mask_frames(net, path, every)
    keep, logits = keep.numpy(), logits.numpy()
    rows = []
    for i, k in enumerate(idx):
        lead_cells = lead_fraction(fr["instance_id"][i], (wf, hf)) >= 0.5
        if not lead_cells.any():
            continue
        lead_fine = lead_fraction(fr["instance_id"][i], (w // sub_stride, h // sub_stride)) >= 0.5
        fine = upsampled_mask(logits[i], keep[i], lead_fine.shape, net.cfg.mask_threshold)
        masks = {"net cells": keep[i], "net sub": fine, "label cells": lead_cells, "label sub": lead_fine}
        x_m, y_m, _ = map(float, vec["lead_pose_ego"][k])
        row = {"episode": episode_id_of(path), "frame": k, "gap_m": straight_gap_m(x_m, y_m)}
        for name, m in masks.items():
            row[name] = mask_ground_gap(m, ground["sub" if name.endswith("sub") else "cells"])
        rows.append(row)
    return rows


def summary(rows: list[dict]) -> list[dict]:
    out = []
    for lo, hi in zip(GAP_BINS_M[:-1], GAP_BINS_M[1:]):
        sel = [r for r in rows if lo <= r["gap_m"] < hi]
        if not sel:
            continue
        g = {"bin": f"{lo:g}-{hi:g} m" if hi < math.inf else f">= {lo:g} m", "frames": len(sel)}
        for v in VARIANTS:
            err = np.array([r[v] - r["gap_m"] for r in sel if r[v] is not None])
            g[v] = {"median": float(np.median(err)) if err.size else math.nan,
                    "median_abs": float(np.median(np.abs(err))) if err.size else math.nan,
                    "short_pct": 100 * float(np.mean(err < -1.0)) if err.size else math.nan,
                    "none_pct": 100 * float(np.mean([r[v] is None for r in sel]))}
        out.append(g)
    return out


def main():
    ap = parser(__doc__)
    ap.add_argument("--sub-stride", type=int, default=2, help="pixels per cell of the finer range")
    args = ap.parse_args()
    net, paths = network_and_episodes(args)
    clearance = SupervisorConfig().lead_clearance_m
    ground = {"cells": mask_ground_range(net.cfg, clearance),
              "sub": mask_ground_range(net.cfg, clearance, stride=args.sub_stride)}
    rows = [r for p in paths for r in frame_rows(net, p, args.every, args.sub_stride, ground)]
    write_rows(args.out, rows)
    print(f"{args.checkpoint}: {len(paths)} episodes, {len(rows)} frames with the lead in view; "
          f"per cell: median error / median |error| (m) / read > 1 m short / no range")
    print("| gap | frames | " + " | ".join(VARIANTS) + " |\n|---|---|" + "---|" * len(VARIANTS))
    for g in summary(rows):
        cells = [f"{g[v]['median']:+.2f} / {g[v]['median_abs']:.2f} / {g[v]['short_pct']:.0f}% / "
                 f"{g[v]['none_pct']:.0f}%" for v in VARIANTS]
        print(f"| {g['bin']} | {g['frames']} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
