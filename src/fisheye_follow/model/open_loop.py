"""Open-loop evaluation on a dataset split: how well the network predicts the expert's labels.

Metrics (means over samples): waypoint ADE / FDE (m), lead position and yaw error in the current
frame (m, deg), lead speed error (m/s), lead-mask IoU of the binarised prediction at the feature
resolution, and the depth error on lead cells (|expected depth - label|, m); overall and per
scenario tag.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import torch

from ..data.episode_store import read_episode_meta
from .config import Config
from .network import yaw_error
from .train import forward_batch, to_device
from .train_data import ClipTrainingSet, collate_clips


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
        image_clip = np.concatenate([[k] * it["images"].shape[0] for k, it in enumerate(items)])
        for key, val in rows.items():
            for j, v in enumerate(val.cpu().numpy()):
                for tag in ["all"] + tags_of[int(items[sample_clip[j]]["episode"])]:
                    per_tag[tag][key].append(float(v))
        for j in range(len(union)):
            if union[j] > 0:
                for tag in ["all"] + tags_of[int(items[image_clip[j]]["episode"])]:
                    per_tag[tag]["mask_iou"].append(float(inter[j] / union[j]))
        for v in depth_err:
            per_tag["all"]["lead_depth_m"].append(v)
    return {tag: {k: float(np.mean(v)) for k, v in vals.items()} | {"samples": len(vals.get("pose_xy_m", []))}
            for tag, vals in per_tag.items()}
