"""Lift-splat geometry for a fisheye camera, as small pure tensor functions.

BEV grid: the ego frame (ISO 8855, rear-axle origin) from ``x_min`` to ``x_max`` (forward) and
``y_min`` to ``y_max`` (left) in square cells of ``cell_m``; tensors are ``(B, C, NX, NY)`` with the
first spatial index along x and the second along y.

Frustum: every feature cell's ray comes from the fisheye model itself (``cam2world`` of the cell
centre, rotated by the mount) — no undistortion. Depth bins are distances *along the ray*
``d_i = d_min + i * step`` (the paper writes camera-z depth, which is undefined beyond 90 degrees of
incidence on a 216 degree lens; the along-ray distance is what the renderer and a LiDAR give).
Because the camera is fixed, the BEV cell of every (feature cell, depth bin) pair is computed once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from ..camera.mount import FisheyeRig


@dataclass(frozen=True)
class BevGrid:
    x_min: float = -8.0
    x_max: float = 32.0
    y_min: float = -20.0
    y_max: float = 20.0
    cell_m: float = 0.5
    z_min: float = -1.0
    z_max: float = 4.0

    @property
    def nx(self) -> int:
        return int(round((self.x_max - self.x_min) / self.cell_m))

    @property
    def ny(self) -> int:
        return int(round((self.y_max - self.y_min) / self.cell_m))

    def cell_centres(self) -> np.ndarray:
        """``(NX, NY, 2)`` cell centres (x, y) in metres."""
        xs = self.x_min + (np.arange(self.nx) + 0.5) * self.cell_m
        ys = self.y_min + (np.arange(self.ny) + 0.5) * self.cell_m
        return np.stack(np.meshgrid(xs, ys, indexing="ij"), -1)


@dataclass(frozen=True)
class DepthBins:
    d_min: float = 1.0
    step: float = 0.5
    count: int = 48

    def centres(self) -> np.ndarray:
        return self.d_min + self.step * np.arange(self.count)

    def index_of(self, depth_m: torch.Tensor) -> torch.Tensor:
        """Bin index of each depth (nearest centre); -1 where outside ``[d_min - step/2, d_max + step/2]``
        or not finite."""
        idx = torch.round((depth_m - self.d_min) / self.step)
        ok = torch.isfinite(depth_m) & (idx >= 0) & (idx < self.count)
        return torch.where(ok, idx, torch.full_like(idx, -1)).long()


def feature_rays_vehicle(rig: FisheyeRig, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """Rays ``(Hf, Wf, 3)`` (vehicle frame) through the centres of the feature cells, and validity."""
    return rig.pixel_grid_rays_vehicle(stride)


def frustum_bev_index(rig: FisheyeRig, stride: int, bins: DepthBins, grid: BevGrid) -> np.ndarray:
    """``(Hf * Wf, D)`` int64: the flat BEV cell (``ix * NY + iy``) of every (feature cell, depth bin)
    frustum point, or -1 when it falls outside the grid, its z range, or the lens."""
    rays, valid = feature_rays_vehicle(rig, stride)
    origin = rig.mount.position_vehicle_m
    d = bins.centres()
    pts = origin[None, None, None, :] + rays[..., None, :] * d[None, None, :, None]  # (Hf, Wf, D, 3)
    ix = np.floor((pts[..., 0] - grid.x_min) / grid.cell_m)
    iy = np.floor((pts[..., 1] - grid.y_min) / grid.cell_m)
    ok = (valid[..., None] & (ix >= 0) & (ix < grid.nx) & (iy >= 0) & (iy < grid.ny)
          & (pts[..., 2] >= grid.z_min) & (pts[..., 2] <= grid.z_max))
    flat = np.where(ok, ix * grid.ny + iy, -1)
    flat = np.nan_to_num(flat, nan=-1).astype(np.int64)
    return flat.reshape(-1, bins.count)


def masked_voxel_pool(features: torch.Tensor, depth_prob: torch.Tensor, keep: torch.Tensor,
                      frustum_index: torch.Tensor, grid: BevGrid) -> torch.Tensor:
    """Splat only the kept feature cells into the BEV grid.

    Args:
        features: ``(B, C, Hf, Wf)`` (already multiplied by the mask).
        depth_prob: ``(B, D, Hf, Wf)`` softmax over depth bins.
        keep: ``(B, Hf, Wf)`` bool, the cells to lift (the binarised semantic mask).
        frustum_index: ``(Hf * Wf, D)`` from :func:`frustum_bev_index`.
    Returns:
        ``(B, C, NX, NY)``: for each BEV cell, the sum over lifted points in it of
        ``depth_prob * feature`` (the outer product of LSS), computed for kept cells only.
    """
    b, c, h, w = features.shape
    cells = grid.nx * grid.ny
    out = features.new_zeros(b * cells, c)
    kb, kc = torch.nonzero(keep.reshape(b, h * w), as_tuple=True)
    if kb.numel() == 0:
        return out.view(b, grid.nx, grid.ny, c).permute(0, 3, 1, 2)
    f = features.reshape(b, c, h * w)[kb, :, kc]  # (K, C)
    p = depth_prob.reshape(b, -1, h * w)[kb, :, kc]  # (K, D)
    vox = frustum_index[kc]  # (K, D)
    ok = vox >= 0
    target = (kb[:, None] * cells + vox)[ok]  # (M,)
    contrib = (p[..., None] * f[:, None, :])[ok]  # (M, C)
    out.index_add_(0, target, contrib)
    return out.view(b, grid.nx, grid.ny, c).permute(0, 3, 1, 2)


def lss_cumsum_pool(features: torch.Tensor, depth_prob: torch.Tensor, frustum_index: torch.Tensor,
                    grid: BevGrid) -> torch.Tensor:
    """Reference: plain Lift-Splat-Shoot voxel pooling of *every* frustum point with the cumsum trick
    (sort points by voxel, cumulative sum, difference at the voxel boundaries)."""
    b, c, h, w = features.shape
    cells = grid.nx * grid.ny
    d = depth_prob.shape[1]
    pts = (depth_prob.reshape(b, d, h * w).permute(0, 2, 1)[..., None]
           * features.reshape(b, c, h * w).permute(0, 2, 1)[:, :, None, :])  # (B, HW, D, C)
    vox = frustum_index[None].expand(b, -1, -1)
    batch = torch.arange(b, device=features.device)[:, None, None].expand_as(vox)
    ok = vox >= 0
    ranks = (batch * cells + vox)[ok]
    x = pts[ok]
    order = torch.argsort(ranks)
    ranks, x = ranks[order], x[order]
    csum = torch.cumsum(x, dim=0)
    last = torch.ones_like(ranks, dtype=torch.bool)
    last[:-1] = ranks[1:] != ranks[:-1]
    csum, ranks_last = csum[last], ranks[last]
    sums = torch.cat([csum[:1], csum[1:] - csum[:-1]])
    out = features.new_zeros(b * cells, c)
    out[ranks_last] = sums
    return out.view(b, grid.nx, grid.ny, c).permute(0, 3, 1, 2)


def relative_pose_torch(pose_a: torch.Tensor, pose_b: torch.Tensor) -> torch.Tensor:
    """Pose of frame b expressed in frame a; ``(..., 3)`` (x, y, yaw) each."""
    dx, dy = pose_b[..., 0] - pose_a[..., 0], pose_b[..., 1] - pose_a[..., 1]
    c, s = torch.cos(pose_a[..., 2]), torch.sin(pose_a[..., 2])
    dyaw = torch.atan2(torch.sin(pose_b[..., 2] - pose_a[..., 2]), torch.cos(pose_b[..., 2] - pose_a[..., 2]))
    return torch.stack([c * dx + s * dy, -s * dx + c * dy, dyaw], -1)


def warp_bev(bev: torch.Tensor, source_in_target: torch.Tensor, grid: BevGrid) -> torch.Tensor:
    """Resample BEV features of a past frame into the current ego frame.

    Args:
        bev: ``(B, C, NX, NY)`` features in the source (past) ego frame.
        source_in_target: ``(B, 3)`` pose of the source frame in the target frame (from odometry):
            a point ``q_s`` of the source frame is ``R q_s + t`` in the target frame.
    Returns:
        ``(B, C, NX, NY)``: bilinear samples; cells that map outside the source grid are zero.
    """
    b = bev.shape[0]
    centres = torch.as_tensor(grid.cell_centres(), dtype=bev.dtype, device=bev.device)  # (NX, NY, 2)
    tx, ty, yaw = source_in_target[:, 0], source_in_target[:, 1], source_in_target[:, 2]
    c, s = torch.cos(yaw)[:, None, None], torch.sin(yaw)[:, None, None]
    qx = centres[None, ..., 0] - tx[:, None, None]
    qy = centres[None, ..., 1] - ty[:, None, None]
    sx = c * qx + s * qy  # R^T (q_t - t)
    sy = -s * qx + c * qy
    # normalised grid_sample coordinates (align_corners=False): last dim is (W index = y, H index = x)
    gx = (sy - grid.y_min) / (grid.y_max - grid.y_min) * 2 - 1
    gy = (sx - grid.x_min) / (grid.x_max - grid.x_min) * 2 - 1
    sample = torch.stack([gx, gy], -1)
    return F.grid_sample(bev, sample, mode="bilinear", padding_mode="zeros", align_corners=False)
