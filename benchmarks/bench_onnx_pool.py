"""The ONNX BEV pooling: the shipped segment sum against a ScatterND(add) scatter, on onnxruntime.

Both graphs pool the same inputs (the default config's frustum and grid; features of a lead-sized
blob of kept cells, random depth distributions): the segment sum of :class:`DensePool` (points
sorted by BEV cell, float64 ``CumSum``, two ``Gather``), and a scatter-add of rows exported as one
``ScatterND(reduction="add")`` (what format 1 of the export did). For 1 and 2 intra-op threads
each graph runs ``--runs`` times, interleaved; reported: the median latency and how many runs
differ from PyTorch's ``masked_voxel_pool`` by more than 1e-4 (onnxruntime's ScatterND adds rows
from several threads without atomics).

    .venv/bin/python benchmarks/bench_onnx_pool.py [--runs 200]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn

from fisheye_follow.camera import default_rig
from fisheye_follow.model.config import ModelConfig
from fisheye_follow.model.geometry import masked_voxel_pool
from fisheye_follow.model.network import FollowNet
from fisheye_follow.runtime.export import DEFAULT_OPSET, DensePool, _ort_session, _torch_export


class _ScatterAddRows(torch.autograd.Function):
    @staticmethod
    def forward(ctx, data, index, rows):
        return data.index_add(0, index[:, 0], rows)

    @staticmethod
    def symbolic(g, data, index, rows):
        return g.op("ScatterND", data, index, rows, reduction_s="add")


class ScatterPool(nn.Module):
    """The format-1 pooling: every in-grid frustum point scatter-added into its BEV cell."""

    def __init__(self, frustum_index, grid):
        super().__init__()
        self.cells, self.nx, self.ny, self.depth = grid.nx * grid.ny, grid.nx, grid.ny, frustum_index.shape[1]
        flat = frustum_index.reshape(-1)
        pts = torch.nonzero(flat >= 0)[:, 0]
        self.register_buffer("point", pts, persistent=False)
        self.register_buffer("point_cell", pts // self.depth, persistent=False)
        self.register_buffer("point_bev", flat[pts].reshape(-1, 1), persistent=False)

    def forward(self, features, depth_prob):
        b, c, h, w = features.shape  # b = 1
        f = features.reshape(b, c, h * w).transpose(1, 2).index_select(1, self.point_cell)
        p = depth_prob.reshape(b, self.depth, h * w).transpose(1, 2).reshape(b, -1).index_select(1, self.point)
        contrib = (p.unsqueeze(-1) * f).reshape(-1, c)
        out = _ScatterAddRows.apply(features.new_zeros(self.cells, c), self.point_bev, contrib)
        return out.view(b, self.nx, self.ny, c).permute(0, 3, 1, 2)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200)
    args = ap.parse_args()
    cfg = ModelConfig()
    net = FollowNet(cfg, default_rig())
    hf, wf = net.feature_size
    g = torch.Generator().manual_seed(0)
    c = cfg.bev_channels  # the export pools after the 1x1 reduction
    keep = torch.zeros(1, hf, wf, dtype=torch.bool)
    keep[:, hf // 2 - 3: hf // 2 + 3, wf // 2 - 4: wf // 2 + 4] = True  # a lead-sized blob: 48 cells
    keep &= net.cell_valid[None]
    feats = torch.randn(1, c, hf, wf, generator=g) * keep[:, None]
    depth = torch.randn(1, cfg.depth_bins, hf, wf, generator=g).mul(3).softmax(1)
    ref = masked_voxel_pool(feats, depth, keep, net.frustum_index, net.grid).numpy()
    feed = {"features": feats.numpy(), "depth_prob": depth.numpy()}
    tmp = Path(tempfile.mkdtemp())
    graphs = {}
    for name, mod in (("segment sum (shipped)", DensePool(net.frustum_index, net.grid)),
                      ("ScatterND add (format 1)", ScatterPool(net.frustum_index, net.grid))):
        path = tmp / f"{name.split()[0]}.onnx"
        with torch.no_grad():
            _torch_export(mod.eval(), (feats, depth), path, list(feed), ["bev"], DEFAULT_OPSET)
        graphs[name] = path
    print(f"{int(keep.sum())} kept cells, {len(DensePool(net.frustum_index, net.grid).point)} in-grid frustum points, "
          f"BEV max |value| {np.abs(ref).max():.3f}; {args.runs} runs each, interleaved\n")
    print("| pooling graph | intra-op threads | median (ms) | runs off PyTorch by > 1e-4 | worst difference |")
    print("|---|---|---|---|---|")
    for threads in (1, 2):
        sessions = {n: _ort_session(p, threads) for n, p in graphs.items()}
        times = {n: [] for n in graphs}
        worst = {n: 0.0 for n in graphs}
        off = {n: 0 for n in graphs}
        for _ in range(args.runs):
            for n, s in sessions.items():
                t0 = time.perf_counter()
                (bev,) = s.run(None, feed)
                times[n].append(time.perf_counter() - t0)
                d = float(np.abs(bev - ref).max())
                worst[n] = max(worst[n], d)
                off[n] += d > 1e-4
        for n in graphs:
            print(f"| {n} | {threads} | {statistics.median(times[n]) * 1e3:.2f} | {off[n]} of {args.runs} | "
                  f"{worst[n]:.2e} |")


if __name__ == "__main__":
    main()
