"""How the lead mask of a checkpoint holds up by where the lead is: near / far, on / off the axis.

    .venv/bin/python benchmarks/mask_by_view.py CHECKPOINT DATA [--split test] [--every 2]
        [--ids FIRST LAST] [--out rows.json]

Only the backbone and the mask head run (no lifting, fusion or planning), on every ``--every``-th
frame of the chosen episodes. Per frame: the binarised mask (threshold ``tau``, lens cells only)
against the cells that are at least half lead; frames whose lead covers no cell by 5 % are left
out. Four groups, by the labelled gap (9 m) and the lead's bearing in the ego frame (10 deg):
missed (nothing kept), elsewhere (cells kept, none on the lead: something else is lifted as the
lead), then the mean recall, precision and IoU of the cells.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from heldout_masks import mask_frames, network_and_episodes, parser, write_rows

from fisheye_follow.data.episode_store import episode_id_of
from fisheye_follow.model.open_loop import mask_failures
from fisheye_follow.model.train_data import lead_fraction

GAP_SPLIT_M = 9.0
BEARING_SPLIT_DEG = 10.0


def frame_rows(net, path, every: int) -> list[dict]:
    hf, wf = net.feature_size
    vec, idx, fr, _, keep = mask_frames(net, path, every)
    frac = torch.from_numpy(np.stack([lead_fraction(m, (wf, hf)) for m in fr["instance_id"]]))
    lead = (frac >= 0.5) & net.cell_valid[None]
    _, missed, elsewhere = mask_failures(keep, lead)
    rows = []
    for i, k in enumerate(idx):
        if not (frac[i] > 0.05).any():
            continue
        x_m, y_m, _ = map(float, vec["lead_pose_ego"][k])
        rows.append({"episode": episode_id_of(path), "frame": k, "gap_m": float(vec["gap_m"][k]),
                     "bearing_deg": math.degrees(math.atan2(y_m, x_m)), "lead_cells": int(lead[i].sum()),
                     "kept_cells": int(keep[i].sum()), "both": int((keep[i] & lead[i]).sum()),
                     "missed": bool(missed[i]), "elsewhere": bool(elsewhere[i])})
    return rows


def _mean(vals) -> float:
    return float(np.mean(vals)) if vals else float("nan")


def summary(rows: list[dict]) -> list[dict]:
    out = []
    for far in (False, True):
        for off_axis in (False, True):
            sel = [r for r in rows if (r["gap_m"] >= GAP_SPLIT_M) == far
                   and (abs(r["bearing_deg"]) >= BEARING_SPLIT_DEG) == off_axis]
            if not sel:
                continue
            out.append({
                "group": f"gap {'>=' if far else '<'} {GAP_SPLIT_M:g} m, bearing {'>=' if off_axis else '<'} "
                         f"{BEARING_SPLIT_DEG:g} deg", "frames": len(sel),
                "missed_pct": 100 * _mean([r["missed"] for r in sel]),
                "elsewhere_pct": 100 * _mean([r["elsewhere"] for r in sel]),
                "recall": _mean([r["both"] / r["lead_cells"] for r in sel if r["lead_cells"]]),
                "precision": _mean([r["both"] / r["kept_cells"] for r in sel if r["kept_cells"]]),
                "iou": _mean([r["both"] / (r["lead_cells"] + r["kept_cells"] - r["both"]) for r in sel
                             if r["lead_cells"] + r["kept_cells"]])})
    return out


def main():
    args = parser(__doc__).parse_args()
    net, paths = network_and_episodes(args)
    rows = [r for p in paths for r in frame_rows(net, p, args.every)]
    write_rows(args.out, rows)
    print(f"{args.checkpoint}: {len(paths)} episodes, {len(rows)} frames with the lead in view")
    print("| group | frames | missed % | elsewhere % | recall | precision | IoU |\n|---|---|---|---|---|---|---|")
    for g in summary(rows):
        print(f"| {g['group']} | {g['frames']} | {g['missed_pct']:.1f} | {g['elsewhere_pct']:.1f} | "
              f"{g['recall']:.2f} | {g['precision']:.2f} | {g['iou']:.2f} |")


if __name__ == "__main__":
    main()
