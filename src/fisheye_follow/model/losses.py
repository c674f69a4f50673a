"""The training loss ``lambda_w L_w + lambda_p L_p + lambda_v L_v + lambda_d L_d + lambda_s L_s``.

- ``L_w``: waypoints, L1 per coordinate (TransFuser's choice; the paper writes a squared norm, which
  lets the far waypoints dominate).
- ``L_p``: lead pose in every frame of the sample (history and current), L1 on x, y and on the
  wrapped yaw difference, averaged over frames.
- ``L_v``: lead speed, smooth L1.
- ``L_d``: depth cross-entropy over the bins, on cells with a depth label.
- ``L_s``: mask BCE against the lead fraction of each cell (lead cells weighted by ``mask_pos_weight``).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from .network import yaw_error


def follow_loss(out: dict, enc: dict, batch: dict, cfg, valid_cells: torch.Tensor) -> tuple[torch.Tensor, dict]:
    t = cfg.train
    terms = {}
    if "waypoints" in out:
        terms["w"] = (out["waypoints"].float() - batch["waypoints"]).abs().mean()
    poses, lbl = out["poses"].float(), batch["lead_poses"]
    terms["p"] = ((poses[..., :2] - lbl[..., :2]).abs().mean() + yaw_error(poses[..., 2], lbl[..., 2]).abs().mean())
    terms["v"] = F.smooth_l1_loss(out["speed"].float(), batch["lead_speed"])
    depth_bin = batch["depth_bin"]
    has = depth_bin >= 0
    if has.any():
        logits = enc["depth_logits"].float().permute(0, 2, 3, 1)[has]
        terms["d"] = F.cross_entropy(logits, depth_bin[has])
    else:
        terms["d"] = enc["depth_logits"].sum() * 0.0
    frac = batch["lead_frac"]
    v = valid_cells[None].expand_as(frac)
    weight = torch.where(frac > 0.05, torch.full_like(frac, t.mask_pos_weight), torch.ones_like(frac))
    terms["s"] = F.binary_cross_entropy_with_logits(enc["mask_logits"].float()[v], frac[v], weight=weight[v])
    lam = {"w": t.lambda_w, "p": t.lambda_p, "v": t.lambda_v, "d": t.lambda_d, "s": t.lambda_s}
    total = sum(lam[k] * terms[k] for k in terms)
    return total, {k: float(v.detach()) for k, v in terms.items()}
