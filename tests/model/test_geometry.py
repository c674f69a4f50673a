"""Lifting geometry: the frustum against the camera model, pooling against plain LSS, the BEV warp."""

import math

import numpy as np
import torch

from fisheye_follow.camera import default_rig
from fisheye_follow.model.geometry import (BevGrid, DepthBins, frustum_bev_index, lss_cumsum_pool,
                                           masked_voxel_pool, relative_pose_torch, warp_bev)

GRID = BevGrid(-4.0, 20.0, -12.0, 12.0, 1.0)
BINS = DepthBins(1.0, 1.0, 24)


def test_frustum_points_project_back_to_their_cells():
    rig = default_rig().resized(128, 96)
    idx = frustum_bev_index(rig, 4, BINS, GRID)
    assert idx.shape == (24 * 32, 24) and (idx >= 0).any()
    rays, valid = rig.pixel_grid_rays_vehicle(4)
    # a kept (cell, bin) point lies in the BEV cell it is assigned to
    cell, b = np.argwhere(idx >= 0)[123]
    p = rig.mount.position_vehicle_m + rays.reshape(-1, 3)[cell] * BINS.centres()[b]
    ix, iy = divmod(int(idx[cell, b]), GRID.ny)
    assert GRID.x_min + ix * GRID.cell_m <= p[0] < GRID.x_min + (ix + 1) * GRID.cell_m
    assert GRID.y_min + iy * GRID.cell_m <= p[1] < GRID.y_min + (iy + 1) * GRID.cell_m
    # and its pixel is where the camera model projects that point
    uv, ok = rig.project_vehicle_points(p[None])
    v, u = divmod(int(cell), 32)
    assert ok.all() and abs(uv[0, 0] - (u * 4 + 1.5)) < 0.05 and abs(uv[0, 1] - (v * 4 + 1.5)) < 0.05
    assert (idx[~valid.reshape(-1)] == -1).all()


def test_masked_pool_equals_lss_cumsum_reference():
    torch.manual_seed(0)
    rig = default_rig().resized(128, 96)
    idx = torch.from_numpy(frustum_bev_index(rig, 4, BINS, GRID))
    b, c, h, w = 2, 5, 24, 32
    feats = torch.randn(b, c, h, w, dtype=torch.float64)
    depth = torch.randn(b, 24, h, w, dtype=torch.float64).softmax(1)
    keep = torch.rand(b, h, w) < 0.2
    masked = feats * keep[:, None]
    ours = masked_voxel_pool(masked, depth, keep, idx, GRID)
    ref = lss_cumsum_pool(masked, depth, idx, GRID)
    assert ours.shape == (b, c, GRID.nx, GRID.ny)
    torch.testing.assert_close(ours, ref, rtol=1e-9, atol=1e-9)
    assert ours.abs().sum() > 0
    # gradients flow to the kept features and the depth distribution
    f = masked.clone().requires_grad_(True)
    d = depth.clone().requires_grad_(True)
    masked_voxel_pool(f, d, keep, idx, GRID).sum().backward()
    assert f.grad[keep[:, None].expand_as(f)].abs().sum() > 0 and d.grad.abs().sum() > 0
    assert f.grad[~keep[:, None].expand_as(f)].abs().sum() == 0


def test_warp_moves_features_by_the_ego_motion():
    bev = torch.zeros(1, 1, GRID.nx, GRID.ny)
    ix, iy = 10, 12  # cell centre x = 6.5 m, y = 0.5 m in the past frame
    bev[0, 0, ix, iy] = 1.0
    # the ego drove 2 m forward: the past frame sits 2 m behind, the feature is now 2 m closer
    out = warp_bev(bev, torch.tensor([[-2.0, 0.0, 0.0]]), GRID)
    assert out[0, 0, ix - 2, iy] > 0.99 and abs(out.sum() - 1) < 1e-5
    # the ego turned 90 degrees right: its old frame is rotated +90 degrees in the new one, so a point
    # ahead of the old frame is now on the left
    rel = torch.tensor([[0.0, 0.0, math.pi / 2]])  # the old frame is rotated +90 deg in the new frame
    out = warp_bev(bev, rel, GRID)
    j = torch.nonzero(out[0, 0] > 0.5)
    x = GRID.x_min + (j[0, 0] + 0.5) * GRID.cell_m
    y = GRID.y_min + (j[0, 1] + 0.5) * GRID.cell_m
    assert abs(x - (-0.5)) < 1e-6 and abs(y - 6.5) < 1e-6


def test_relative_pose_matches_numpy_helper():
    from fisheye_follow.sim.odometry import relative_pose

    a, b = (1.0, 2.0, 0.3), (4.0, -1.0, 2.9)
    np.testing.assert_allclose(relative_pose_torch(torch.tensor(a), torch.tensor(b)).numpy(), relative_pose(a, b),
                               atol=1e-6)
