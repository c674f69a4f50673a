"""How the network's gap reads while the lifted mask holds a second blob besides the lead's, from traces.

For each ``fisheye-follow trace --out`` file: the steps (after 3 s, with a network gap) whose kept mask
cells exceed its largest blob's by at least ``--cells``, and the error of the network's gap, calibrated
as a checkpoint's supervisor settings say (``net_gap_scale``, ``net_gap_offset_m``; the shipped file's by
default), against the gap along the lead's path, there and elsewhere (mean and mean |error|, m). Every kept cell is lifted into the BEV,
a second blob's too; the geometric range and the trail read the largest blob only.

    .venv/bin/python benchmarks/second_blob.py out/trace_route_0.json ... [--cells 5] [--checkpoint C]
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("traces", nargs="+")
    ap.add_argument("--cells", type=int, default=5, help="a second blob: at least this many cells outside the largest")
    ap.add_argument("--checkpoint", default=None, help="whose gap calibration to apply (default: the shipped file)")
    args = ap.parse_args()
    from fisheye_follow.agents.e2e import checkpoint_supervisor
    from fisheye_follow.model.shipped import shipped_checkpoint

    sup = checkpoint_supervisor(args.checkpoint or shipped_checkpoint())
    scale, offset = sup.net_gap_scale, sup.net_gap_offset_m
    print(f"| trace | steps | with a second blob of {args.cells}+ cells | network gap error there, mean / mean abs (m) | "
          "elsewhere, mean / mean abs (m) |")
    print("|---|---|---|---|---|")
    for path in args.traces:
        rows = [r for r in json.load(open(path))["rows"] if r["t_s"] >= 3.0 and r.get("net_gap_m") is not None
                and r.get("blob_cells") is not None]
        extra = np.array([r["mask_cells"] - r["blob_cells"] for r in rows])
        err = np.array([scale * r["net_gap_m"] + offset - r["gap_m"] for r in rows])
        two = extra >= args.cells

        def cell(m):
            return f"{err[m].mean():+.2f} / {np.abs(err[m]).mean():.2f}" if m.any() else "-"

        print(f"| {path} | {len(rows)} | {int(two.sum())} ({100 * two.mean():.1f} %) | {cell(two)} | {cell(~two)} |")


if __name__ == "__main__":
    main()
