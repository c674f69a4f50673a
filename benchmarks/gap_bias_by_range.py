"""The calibrated network gap's bias by range, per trace and pooled, from stored traces.

``fisheye-follow calibrate-gap`` fits one line, true gap ~ offset + scale x the network's reading,
over the steps of six random training scenarios. Whether a calibration by range could do better
depends on whether the bias left after that line is a function of the range (the same in every
scene) or of the scene. This prints, for each trace (``fisheye-follow trace --out``) and for named
groups of them, the mean of (calibrated reading - true gap) in bins of the network's reading, over
the steps ``calibration_pairs`` keeps (lead seen, near the car's axis, after the warm-up):

    .venv/bin/python benchmarks/gap_bias_by_range.py out/s33_cal/random_9000[1-6].json \\
        --group fit=random_9000[1-6] --group validation=random_900{07..12} --scale 1.0165 --offset -0.3982

A bin with fewer than ``--min-steps`` steps is left out.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
from pathlib import Path

import numpy as np

from fisheye_follow.eval.gap_calibration import calibration_pairs

EDGES_M = (2.0, 3.0, 4.0, 5.0, 6.0, 6.5, 7.0, 7.5, 8.0, 9.0, 10.0, 12.0)


def bias_by_bin(net_m: np.ndarray, true_m: np.ndarray, scale: float, offset_m: float,
                edges_m=EDGES_M, min_steps: int = 10) -> list[tuple[float, float, float, int]]:
    """``(low, high, mean bias (m), steps)`` per bin of the network's reading ``net_m`` (``(K,)``)
    with at least ``min_steps`` steps; bias = ``offset_m + scale * net_m - true_m``."""
    err = offset_m + scale * net_m - true_m
    out = []
    for lo, hi in zip(edges_m[:-1], edges_m[1:]):
        m = (net_m >= lo) & (net_m < hi)
        if m.sum() >= min_steps:
            out.append((lo, hi, float(err[m].mean()), int(m.sum())))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("traces", nargs="+", type=Path)
    p.add_argument("--group", action="append", default=[], metavar="NAME=GLOB",
                   help="also pool the traces whose file stem matches GLOB (several globs: comma-separated)")
    p.add_argument("--scale", type=float, default=1.0165, help="the calibration's scale (the shipped settings')")
    p.add_argument("--offset", type=float, default=-0.3982, help="the calibration's offset (m)")
    p.add_argument("--min-steps", type=int, default=10)
    args = p.parse_args(argv)
    pairs = {path.stem: calibration_pairs(json.loads(path.read_text())["rows"]) for path in args.traces}
    rows = list(pairs.items())
    for spec in args.group:
        name, _, globs = spec.partition("=")
        members = [k for k in pairs if any(fnmatch.fnmatch(k, g) for g in globs.split(","))]
        if members:
            rows.append((f"{name} ({len(members)})", tuple(np.concatenate([pairs[k][i] for k in members]) for i in (0, 1))))
    bins = [f"{lo:g}-{hi:g}" for lo, hi in zip(EDGES_M[:-1], EDGES_M[1:])]
    print("| trace | steps | mean abs (m) | " + " | ".join(bins) + " |")
    print("|---|---|---|" + "---|" * len(bins))
    for name, (net, true) in rows:
        cells = {f"{lo:g}-{hi:g}": f"{b:+.2f} ({n})" for lo, hi, b, n in bias_by_bin(net, true, args.scale, args.offset,
                                                                                     min_steps=args.min_steps)}
        mae = float(np.mean(np.abs(args.offset + args.scale * net - true))) if len(net) else float("nan")
        print(f"| {name} | {len(net)} | {mae:.3f} | " + " | ".join(cells.get(b, "") for b in bins) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
