"""The end-to-end following network of the paper (Section III), in one file.

Per frame (:meth:`FollowNet.encode_frame`)::

    image (B, 3, H, W)
      -> EfficientNet, four scales H/4 .. H/32 -> upsample + fuse convs -> F (B, C, H/s, W/s)
      -> depth head: softmax over D bins          -> Dp (B, D, H/s, W/s)
      -> mask head:  sigmoid                      -> S  (B, H/s, W/s);  S_hat = [S >= tau]
      -> lift only the cells with S_hat = 1: outer product (S_hat * F) x Dp, pooled into the BEV grid
      -> B (B, C, NX, NY)   (the fisheye frustum is precomputed from the camera model)

Over time (:meth:`FollowNet.fuse_and_plan`): N history BEVs, warped into the current ego frame with
odometry, are encoded, run through a GRU (oldest first) with a pose head after every step (the lead's
pose in each frame, in the current ego frame), then the current frame; the lead's speed comes from
the current frame and one frame a fixed interval earlier (and, with ``velocity_extra_s``, more past
frames at their own fixed intervals); the planning head (MLP, then a GRU with a
128-d hidden state fed its own last waypoint, starting at (0, 0)) outputs 10 waypoint increments,
summed into waypoints 0.3 s apart.

Gradients and the mask: ``S_hat`` is a hard 0/1 mask, detached, so the lifting of background cells
is blocked in the forward pass and no planning gradient reaches the mask head through the
threshold; the mask head learns from its own BCE loss. (A straight-through estimator would let the
planning loss pull background cells in again — the shortcut the mask exists to remove.)
"""

from __future__ import annotations

import math

import torch
import torch.nn as nn
import torch.nn.functional as F
from efficientnet_pytorch import EfficientNet

from ..camera.mount import FisheyeRig
from .config import ModelConfig
from .geometry import BevGrid, DepthBins, frustum_bev_index, masked_voxel_pool, warp_bev

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
#: Channels of efficientnet_pytorch's endpoints reduction_2..5 (strides 4, 8, 16, 32) per variant.
ENDPOINT_CHANNELS = {"efficientnet-b0": (24, 40, 112, 320), "efficientnet-b1": (24, 40, 112, 320),
                     "efficientnet-b2": (24, 48, 120, 352), "efficientnet-b3": (32, 48, 136, 384)}


def conv_bn_relu(cin, cout, k=3, stride=1):
    return nn.Sequential(nn.Conv2d(cin, cout, k, stride, k // 2, bias=False), nn.BatchNorm2d(cout),
                         nn.ReLU(inplace=True))


class MultiScaleBackbone(nn.Module):
    """EfficientNet features at H/4, H/8, H/16, H/32, upsampled to H/stride and fused by convolutions."""

    def __init__(self, name: str, out_channels: int, stride: int):
        super().__init__()
        if name not in ENDPOINT_CHANNELS:
            raise ValueError(f"unsupported backbone {name}; known: {sorted(ENDPOINT_CHANNELS)}")
        self.net = EfficientNet.from_name(name)  # random init: no weights can be downloaded here
        del self.net._fc, self.net._conv_head, self.net._bn1  # the head is not used
        self.stride = stride
        chans = ENDPOINT_CHANNELS[name]
        self.lateral = nn.ModuleList([nn.Conv2d(c, out_channels, 1) for c in chans])
        self.fuse = nn.Sequential(conv_bn_relu(4 * out_channels, out_channels), conv_bn_relu(out_channels, out_channels))

    def _endpoints(self, x):
        """reduction_2..5 of efficientnet_pytorch's extract_endpoints, without the unused head."""
        net = self.net
        x = net._swish(net._bn0(net._conv_stem(x)))
        ends, prev = [], x
        n = len(net._blocks)
        for idx, block in enumerate(net._blocks):
            rate = net._global_params.drop_connect_rate
            if rate:
                rate *= float(idx) / n
            x = block(x, drop_connect_rate=rate)
            if prev.size(2) > x.size(2):
                ends.append(prev)
            prev = x
        ends.append(x)
        return ends[1:5]  # strides 4, 8, 16, 32

    def forward(self, images):
        feats = self._endpoints(images)
        h, w = images.shape[-2] // self.stride, images.shape[-1] // self.stride
        ups = [F.interpolate(lat(f), size=(h, w), mode="bilinear", align_corners=False) if f.shape[-1] != w else lat(f)
               for lat, f in zip(self.lateral, feats)]
        return self.fuse(torch.cat(ups, 1))


class BevEncoder(nn.Module):
    """One frame's (reduced, warped) BEV (C', NX, NY) -> a flat embedding (E,)."""

    def __init__(self, cin, embedding, nx, ny):
        super().__init__()
        self.conv = nn.Sequential(conv_bn_relu(cin, cin, stride=2), conv_bn_relu(cin, cin, stride=2),
                                  conv_bn_relu(cin, 32, stride=2))
        with torch.no_grad():
            n = self.conv(torch.zeros(1, cin, nx, ny)).numel()
        self.fc = nn.Sequential(nn.Flatten(), nn.Linear(n, embedding), nn.ReLU(inplace=True))

    def forward(self, bev):
        return self.fc(self.conv(bev))


def mlp(cin, hidden, cout):
    return nn.Sequential(nn.Linear(cin, hidden), nn.ReLU(inplace=True), nn.Linear(hidden, cout))


class FollowNet(nn.Module):
    def __init__(self, cfg: ModelConfig, rig: FisheyeRig):
        super().__init__()
        self.cfg = cfg
        w, h = cfg.image_size
        self.rig = rig if rig.camera.size == (w, h) else rig.resized(w, h)
        self.grid = BevGrid(cfg.bev_x_m[0], cfg.bev_x_m[1], cfg.bev_y_m[0], cfg.bev_y_m[1], cfg.bev_cell_m)
        self.bins = DepthBins(cfg.depth_min_m, cfg.depth_step_m, cfg.depth_bins)
        c = cfg.feature_channels
        self.backbone = MultiScaleBackbone(cfg.backbone, c, cfg.feature_stride)
        self.depth_head = nn.Conv2d(c, cfg.depth_bins, 1)
        self.mask_head = nn.Sequential(conv_bn_relu(c, c), nn.Conv2d(c, 1, 1))
        nn.init.constant_(self.mask_head[-1].bias, -2.0)  # the lead is a small part of the image
        self.register_buffer("frustum_index",
                             torch.from_numpy(frustum_bev_index(self.rig, cfg.feature_stride, self.bins, self.grid)),
                             persistent=False)
        _, valid = self.rig.pixel_grid_rays_vehicle(cfg.feature_stride)
        self.register_buffer("cell_valid", torch.from_numpy(valid), persistent=False)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)
        g = self.grid
        # a linear 1x1 channel reduction, once per image: it commutes with the (linear) warp, so the
        # per-sample warps and encoders work on bev_channels instead of feature_channels
        self.bev_reduce = nn.Conv2d(c, cfg.bev_channels, 1, bias=False)  # no bias: no lead, no BEV
        self.bev_encoder = BevEncoder(cfg.bev_channels, cfg.frame_embedding, g.nx, g.ny)
        self.fusion = nn.GRUCell(cfg.frame_embedding, cfg.fusion_hidden)
        self.pose_head = mlp(cfg.fusion_hidden, 128, 3)  # lead (x, y, yaw) in the current ego frame
        self.velocity_head = mlp((2 + len(cfg.velocity_extra_s)) * cfg.frame_embedding, 128, 1)  # lead speed (m/s)
        if not cfg.perception_only:
            self.plan_in = mlp(cfg.fusion_hidden, 256, cfg.planner_hidden)
            self.planner = nn.GRUCell(2, cfg.planner_hidden)
            self.plan_out = nn.Linear(cfg.planner_hidden, 2)
            if cfg.planner_ego_motion:
                # the ego's odometry speed and yaw rate, added to the planner's initial hidden state;
                # zero-initialised so that a network trained without it starts unchanged
                self.ego_motion_in = mlp(2, 64, cfg.planner_hidden)
                nn.init.zeros_(self.ego_motion_in[-1].weight)
                nn.init.zeros_(self.ego_motion_in[-1].bias)

    # ------------------------------------------------------------------ per frame
    def features(self, images: torch.Tensor) -> torch.Tensor:
        """Images ``(B, 3, H, W)`` in [0, 1] -> fused backbone features ``(B, C, Hf, Wf)`` (ImageNet-normalised input)."""
        return self.backbone((images - self.mean) / self.std)

    def mask_keep(self, mask_logits: torch.Tensor) -> torch.Tensor:
        """Mask logits ``(B, Hf, Wf)`` -> the cells to lift ``(B, Hf, Wf)`` bool: the lead mask binarised at
        ``mask_threshold`` (no gradient through it) inside the lens; every lens cell without the mask."""
        if not self.cfg.use_mask:
            return self.cell_valid[None].expand(mask_logits.shape[0], -1, -1)
        return (torch.sigmoid(mask_logits.detach()) >= self.cfg.mask_threshold) & self.cell_valid[None]

    def encode_frame(self, images: torch.Tensor, gt_mask: torch.Tensor | None = None,
                     use_gt: torch.Tensor | None = None, keep_filter=None) -> dict:
        """Images ``(B, 3, H, W)`` in [0, 1] -> BEV ``(B, C', NX, NY)`` plus the per-cell heads.

        ``gt_mask (B, Hf, Wf)``: lift with this mask instead of the predicted one (teacher forcing
        early in training); ``use_gt (B,)`` bool picks, per image, the ground truth (True) or the
        prediction. ``keep_filter``: a function of the binarised predicted mask ``(B, Hf, Wf)`` bool
        giving the cells to lift (at inference, :func:`~fisheye_follow.model.mask_blob.keep_largest_blob`).
        Returns ``bev``, ``depth_logits (B, D, Hf, Wf)``, ``mask_logits (B, Hf, Wf)``,
        ``keep (B, Hf, Wf)`` (the binarised mask actually used) and ``dropped_cells (B,)`` (the predicted
        mask's cells that ``keep_filter`` left out; zeros without it).
        """
        feats = self.features(images)
        depth_logits = self.depth_head(feats)
        mask_logits = self.mask_head(feats)[:, 0]
        keep = self.mask_keep(mask_logits)
        dropped = torch.zeros(keep.shape[0], dtype=torch.long, device=keep.device)
        if keep_filter is not None:
            lifted = keep_filter(keep)
            dropped = (keep & ~lifted).sum((1, 2))
            keep = lifted
        if self.cfg.use_mask and gt_mask is not None:
            gt = (gt_mask >= 0.5) & self.cell_valid[None]
            keep = gt if use_gt is None else torch.where(use_gt[:, None, None], gt, keep)
        masked = feats * keep[:, None].to(feats.dtype)  # S_hat (.) F, the hard mask carries no gradient
        depth_prob = depth_logits.float().softmax(1)
        bev = self.bev_reduce(masked_voxel_pool(masked.float(), depth_prob, keep, self.frustum_index, self.grid))
        return {"bev": bev, "depth_logits": depth_logits, "mask_logits": mask_logits, "keep": keep,
                "dropped_cells": dropped}

    # ------------------------------------------------------------------ over time
    def fuse_and_plan(self, bev_current: torch.Tensor, bev_history: list[torch.Tensor],
                      history_in_current: list[torch.Tensor], bev_velocity: torch.Tensor,
                      velocity_in_current: torch.Tensor, ego_motion: torch.Tensor | None = None,
                      bev_velocity_extra: list[torch.Tensor] = (), velocity_extra_in_current: list[torch.Tensor] = ()
                      ) -> dict:
        """Temporal fusion and planning for a batch of samples.

        Args:
            bev_current: ``(B, C, NX, NY)``.
            bev_history: N tensors ``(B, C, NX, NY)``, oldest first (may be empty).
            history_in_current: N tensors ``(B, 3)``: pose of each history ego frame in the current
                ego frame (odometry), for the warp.
            bev_velocity, velocity_in_current: the frame a fixed interval earlier, for the velocity head.
            ego_motion: ``(B, 2)`` odometry speed (m/s) and yaw rate (rad/s) of the current frame;
                needed when ``cfg.planner_ego_motion``.
            bev_velocity_extra, velocity_extra_in_current: one ``(B, C, NX, NY)`` and one ``(B, 3)`` per
                interval of ``cfg.velocity_extra_s`` (that order): the velocity head's further past frames.
        Returns:
            ``poses (B, N + 1, 3)`` lead pose per frame (history oldest first, current last) in the
            current ego frame, ``speed (B,)`` lead speed, ``waypoints (B, K, 2)`` (absent for the
            perception-only network).
        """
        b = bev_current.shape[0]
        if len(bev_velocity_extra) != len(self.cfg.velocity_extra_s) or \
                len(velocity_extra_in_current) != len(bev_velocity_extra):
            raise ValueError(f"this network's velocity head reads {len(self.cfg.velocity_extra_s)} more past frames, "
                             f"got {len(bev_velocity_extra)} (and {len(velocity_extra_in_current)} poses)")
        hist, cur, vel_emb = self._frame_embeddings(bev_current, bev_history, history_in_current,
                                                    [bev_velocity, *bev_velocity_extra],
                                                    [velocity_in_current, *velocity_extra_in_current])
        h = bev_current.new_zeros(b, self.cfg.fusion_hidden)
        poses = []
        for emb in hist:
            h = self.fusion(emb, h)
            poses.append(self.pose_head(h))
        fused = self.fusion(cur, h)
        poses.append(self.pose_head(fused))
        speed = self.velocity_head(torch.cat([cur, *vel_emb], 1))[:, 0]
        out = {"poses": torch.stack(poses, 1), "speed": speed, "fused": fused}
        if not self.cfg.perception_only:
            out["waypoints"] = self.plan(fused, ego_motion)
        return out

    def _frame_embeddings(self, bev_current, bev_history, history_in_current, bev_velocity, velocity_in_current):
        """Warp the past frames into the current one and embed every frame: ``(history embeddings
        [N x (B, E)], current (B, E), velocity frames [V x (B, E)])``; ``bev_velocity`` and
        ``velocity_in_current`` are lists of V frames and poses.

        In training each frame position is its own call (BatchNorm normalises over the batch of one
        position). In eval mode BatchNorm is a fixed affine map, so all ``N + V + 1`` frames go through the
        warp and the encoder as one batch: the same numbers in two calls instead of ``2N + 2V + 1`` (at
        batch 1 the small BEV convolutions cost little more than their dispatch).
        """
        past, rels = list(bev_history) + list(bev_velocity), list(history_in_current) + list(velocity_in_current)
        n = len(bev_history)
        if self.training:
            emb = [self.bev_encoder(warp_bev(bev, rel, self.grid)) for bev, rel in zip(past, rels)]
            return emb[:n], self.bev_encoder(bev_current), emb[n:]
        b, m = bev_current.shape[0], len(past)
        warped = warp_bev(torch.cat(past), torch.cat(rels), self.grid)
        emb = self.bev_encoder(torch.cat([warped, bev_current]))
        chunks = [emb[i * b:(i + 1) * b] for i in range(m)]
        return chunks[:n], emb[m * b:], chunks[n:]

    def forward(self, images, gt_mask, current_idx, history_idx, history_rel, velocity_idx, velocity_rel,
                use_gt=None, ego_motion=None, velocity_extra_idx=None, velocity_extra_rel=None):
        """A training batch: encode ``images (U, 3, H, W)`` once, then fuse and plan each sample, whose
        frames are given as indices into the encoded images (``history_idx (M, N)`` oldest first;
        ``velocity_extra_idx (M, V)`` and ``velocity_extra_rel (M, V, 3)`` the frames of ``velocity_extra_s``)."""
        enc = self.encode_frame(images, gt_mask, use_gt)
        bev = enc["bev"]
        n = history_idx.shape[1]
        v = 0 if velocity_extra_idx is None else velocity_extra_idx.shape[1]
        out = self.fuse_and_plan(bev[current_idx], [bev[history_idx[:, i]] for i in range(n)],
                                 [history_rel[:, i] for i in range(n)], bev[velocity_idx], velocity_rel,
                                 ego_motion, [bev[velocity_extra_idx[:, i]] for i in range(v)],
                                 [velocity_extra_rel[:, i] for i in range(v)])
        return out, enc

    def plan(self, fused: torch.Tensor, ego_motion: torch.Tensor | None = None) -> torch.Tensor:
        """Autoregressive GRU: hidden from the fused feature (plus the ego motion when configured),
        input the last waypoint, (0, 0) first."""
        hidden = self.plan_in(fused)
        if self.cfg.planner_ego_motion:
            if ego_motion is None:
                raise ValueError("this network's planner needs ego_motion (B, 2): odometry speed and yaw rate")
            scale = ego_motion.new_tensor([0.1, 1.0])  # speed in 10 m/s, yaw rate in rad/s
            hidden = hidden + self.ego_motion_in(ego_motion.to(hidden.dtype) * scale)
        wp = fused.new_zeros(fused.shape[0], 2)
        out = []
        for _ in range(self.cfg.n_waypoints):
            hidden = self.planner(wp, hidden)
            wp = wp + self.plan_out(hidden)
            out.append(wp)
        return torch.stack(out, 1)

    @property
    def feature_size(self) -> tuple[int, int]:
        """(Hf, Wf) of the feature map."""
        return self.cfg.feature_size


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


def yaw_error(pred_yaw: torch.Tensor, true_yaw: torch.Tensor) -> torch.Tensor:
    """Wrapped difference (rad)."""
    d = pred_yaw - true_yaw
    return torch.atan2(torch.sin(d), torch.cos(d))


