"""Open-loop evaluation on a dataset split: how well the network predicts the expert's labels.

Metrics (means over samples): waypoint ADE / FDE (m), lead position and yaw error in the current
frame (m, deg), lead speed error (m/s), lead-mask IoU of the binarised prediction at the feature
resolution, and the depth error on lead cells (|expected depth - label|, m); overall, per
scenario tag, and per range of the gap to the lead (:data:`GAP_BINS_M`, keys ``gap 2-3.5 m``, ...,
from the labelled lead pose): a learned follower drifts to short gaps the expert rarely drives at,
and the overall mean hides how the network reads the lead there. Rows per bearing of the lead
(:data:`BEARING_BINS_DEG`: a lead seen off the optical axis, as in a turn) likewise.

``mask_missed``: the share of images that show the lead (some cell is half lead) where the
binarised mask keeps no cell at all, so nothing is lifted and the lead is lost in closed loop.
``mask_elsewhere``: the share of those images where the mask keeps cells, none of them on the
lead: something else (a road marking, another car) is lifted as the lead.
The gap and bearing rows take the mask metrics of the samples' current images.
"""

from __future__ import annotations

import bisect

from collections import defaultdict

import numpy as np
import torch

from ..data.episode_store import read_episode_meta
from ..protocol import straight_gap_m
from .config import Config
from .network import yaw_error
from .train import forward_batch, to_device
from .train_data import ClipTrainingSet, collate_clips


#: Gap ranges (m, bumper to bumper) of the per-gap rows; the last is open-ended.
GAP_BINS_M = (0.0, 2.0, 3.5, 5.0, 8.0, 12.0)
#: Their row names, in order.
GAP_ROWS = tuple(f"gap {lo:g}-{hi:g} m" for lo, hi in zip(GAP_BINS_M[:-1], GAP_BINS_M[1:])) + (
    f"gap >{GAP_BINS_M[-1]:g} m",)


#: Bearings (deg, absolute, of the lead's position in the ego frame) that start a row each; a lead
#: within the first is near the axis and gets no bearing row.
BEARING_BINS_DEG = (10.0, 25.0)
BEARING_ROWS = (f"bearing {BEARING_BINS_DEG[0]:g}-{BEARING_BINS_DEG[1]:g} deg", f"bearing >{BEARING_BINS_DEG[1]:g} deg")


def bearing_bin(lead_xy_ego_m) -> str | None:
    """The bearing row of a lead at ``(x, y)`` (m) in the ego frame, or None near the axis."""
    x, y = map(float, lead_xy_ego_m)
    i = bisect.bisect_right(BEARING_BINS_DEG, abs(np.degrees(np.arctan2(y, x))))
    return None if i == 0 else BEARING_ROWS[i - 1]


def mask_failures(keep: torch.Tensor, lead: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Per image, from the kept cells and the lead cells (both ``(B, Hf, Wf)`` bool): whether the
    lead is in view, whether the mask then keeps nothing (missed), and whether it keeps cells but
    none on the lead (elsewhere); three ``(B,)`` bool tensors."""
    shown = lead.flatten(1).any(1)
    kept = keep.flatten(1).any(1)
    on_lead = (keep & lead).flatten(1).any(1)
    return shown, shown & ~kept, shown & kept & ~on_lead


def gap_bin(lead_xy_ego_m) -> str:
    """The per-gap row of a lead at ``(x, y)`` (m) in the ego frame (straight-line gap)."""
    return GAP_ROWS[bisect.bisect_right(GAP_BINS_M[1:], straight_gap_m(*map(float, lead_xy_ego_m)))]


@torch.no_grad()
def open_loop_metrics(net, data: ClipTrainingSet, cfg: Config, device="cpu", max_items: int | None = None,
                      batch_clips: int = 2) -> dict:
    net.eval()
    module = net.module if hasattr(net, "module") else net
    centres = torch.as_tensor(module.bins.centres(), dtype=torch.float32, device=device)
    per_tag: dict[str, dict[str, list]] = defaultdict(lambda: defaultdict(list))
    tags_of = {e: read_episode_meta(ep.path)["tags"] or ["untagged"] for e, ep in enumerate(data.episodes)}
    n = len(data) if max_items is None else min(len(data), max_items)
    for start in range(0, n, batch_clips):
        items = [data[i] for i in range(start, min(n, start + batch_clips))]
        batch = to_device(collate_clips(items), device)
        _, _, out, enc = forward_batch(net, batch, cfg, use_gt_mask=False)
        lbl_p = batch["lead_poses"][:, -1]
        pred_p = out["poses"][:, -1]
        rows = {
            "pose_xy_m": (pred_p[:, :2] - lbl_p[:, :2]).norm(dim=-1),
            "pose_yaw_deg": yaw_error(pred_p[:, 2], lbl_p[:, 2]).abs() * 180 / np.pi,
            "speed_mps": (out["speed"] - batch["lead_speed"]).abs(),
        }
        if "waypoints" in out:
            d = (out["waypoints"] - batch["waypoints"]).norm(dim=-1)
            rows["ade_m"], rows["fde_m"] = d.mean(1), d[:, -1]
        # per image: mask IoU and depth error on lead cells
        pred = enc["keep"]
        gt = batch["lead_frac"] >= 0.5
        inter = (pred & gt).flatten(1).sum(1).float()
        union = (pred | gt).flatten(1).sum(1).float()
        expected = (enc["depth_logits"].float().softmax(1) * centres[None, :, None, None]).sum(1)
        has = (batch["depth_bin"] >= 0) & gt
        label_d = centres[batch["depth_bin"].clamp_min(0)]
        depth_err = [float((expected[i] - label_d[i])[has[i]].abs().mean()) for i in range(len(has)) if has[i].any()]
        sample_clip = np.concatenate([[k] * it["current_idx"].numel() for k, it in enumerate(items)])
        lead_xy = lbl_p[:, :2].cpu().numpy()
        place_rows = [[gap_bin(xy)] + [b for b in [bearing_bin(xy)] if b] for xy in lead_xy]
        image_clip = np.concatenate([[k] * it["images"].shape[0] for k, it in enumerate(items)])
        for key, val in rows.items():
            for j, v in enumerate(val.cpu().numpy()):
                for tag in ["all", *place_rows[j]] + tags_of[int(items[sample_clip[j]]["episode"])]:
                    per_tag[tag][key].append(float(v))
        shown, missed, elsewhere = mask_failures(pred, gt)
        image_rows = defaultdict(list)  # image -> the gap / bearing rows of the sample it is current in
        for j, i in enumerate(batch["current_idx"].cpu().numpy()):
            image_rows[int(i)] += place_rows[j]
        for j in range(len(union)):
            groups = ["all", *image_rows.get(j, [])] + tags_of[int(items[image_clip[j]]["episode"])]
            for tag in groups:
                if union[j] > 0:
                    per_tag[tag]["mask_iou"].append(float(inter[j] / union[j]))
                if shown[j]:
                    per_tag[tag]["mask_missed"].append(float(missed[j]))
                    per_tag[tag]["mask_elsewhere"].append(float(elsewhere[j]))
        for v in depth_err:
            per_tag["all"]["lead_depth_m"].append(v)
    return {tag: {k: float(np.mean(v)) for k, v in vals.items()} | {"samples": len(vals.get("pose_xy_m", []))}
            for tag, vals in per_tag.items()}


TABLE_KEYS = ("ade_m", "fde_m", "pose_xy_m", "pose_yaw_deg", "speed_mps", "mask_iou", "mask_missed", "mask_elsewhere")


def format_open_loop_table(metrics: dict) -> str:
    """Markdown: one row per group of :func:`open_loop_metrics` (all, the gap ranges, the bearing
    ranges, the tags)."""
    tags = sorted(t for t in metrics if t != "all" and t not in GAP_ROWS and t not in BEARING_ROWS)
    groups = [t for t in ("all", *GAP_ROWS, *BEARING_ROWS, *tags) if t in metrics]
    lines = ["| samples of | " + " | ".join(TABLE_KEYS) + " | samples |", "|---" * (len(TABLE_KEYS) + 2) + "|"]
    for tag in groups:
        row = metrics[tag]
        cells = [f"{row[k]:.2f}" if k in row else "-" for k in TABLE_KEYS]
        lines.append(f"| {tag} | " + " | ".join(cells) + f" | {row.get('samples', 0)} |")
    return "\n".join(lines)
