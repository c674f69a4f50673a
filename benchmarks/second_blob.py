"""How the network's gap reads while the lifted mask holds a second blob besides the lead's.

From traces: for each ``fisheye-follow trace --out`` file, the steps (after 3 s, with a network gap) whose
kept mask cells exceed its largest blob's by at least ``--cells``, and the error of the network's gap,
calibrated as a checkpoint's supervisor settings say (``net_gap_scale``, ``net_gap_offset_m``; the
shipped file's by default), against the gap along the lead's path, there and elsewhere (mean and mean
|error|, m). Every kept cell is lifted into the BEV, a second blob's too; the geometric range and the
trail read the largest blob only.

With ``--picture SCENARIO SEED T [T ...] --out PNG`` instead: the e2e agent (the checkpoint on
onnxruntime, one thread, its own settings) drives the scenario, and at each time T the fisheye view is
drawn with the mask's largest blob (magenta) and its other kept cells (cyan), labelled with the true gap
and the network's.

    .venv/bin/python benchmarks/second_blob.py out/trace_route_0.json ... [--cells 5] [--checkpoint C]
    .venv/bin/python benchmarks/second_blob.py --picture route_dusk 0 245.0 245.7 --out blob.png [--onnx DIR]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

OTHER_CELLS_RGB = (40, 230, 255)


def gap_errors(traces, cells: int, scale: float, offset: float) -> None:
    print(f"| trace | steps | with a second blob of {cells}+ cells | network gap error there, mean / mean abs (m) | "
          "elsewhere, mean / mean abs (m) |")
    print("|---|---|---|---|---|")
    for path in traces:
        rows = [r for r in json.load(open(path))["rows"] if r["t_s"] >= 3.0 and r.get("net_gap_m") is not None
                and r.get("blob_cells") is not None]
        extra = np.array([r["mask_cells"] - r["blob_cells"] for r in rows])
        err = np.array([scale * r["net_gap_m"] + offset - r["gap_m"] for r in rows])
        two = extra >= cells

        def cell(m):
            return f"{err[m].mean():+.2f} / {np.abs(err[m]).mean():.2f}" if m.any() else "-"

        print(f"| {path} | {len(rows)} | {int(two.sum())} ({100 * two.mean():.1f} %) | {cell(two)} | {cell(~two)} |")


def picture(checkpoint, onnx_dir, scenario: str, seed: int, times_s: list[float], out) -> None:
    import cv2
    import torch

    from fisheye_follow.agents.e2e import load_e2e_agent
    from fisheye_follow.model.mask_blob import largest_blob
    from fisheye_follow.eval.closed_loop import run_episode
    from fisheye_follow.protocol import straight_gap_m
    from fisheye_follow.viz.frames import grid, label, mask_overlay, write_png

    torch.set_num_threads(1)
    agent = load_e2e_agent(checkpoint, backend="onnxruntime", onnx_dir=onnx_dir)
    wanted, panels, seen = sorted(times_s), [], {}
    step = agent.step

    def step_keeping_the_image(obs):  # the callback gets the next frame; draw the one the agent saw
        seen["image"] = obs.image
        return step(obs)

    agent.step = step_keeping_the_image

    class Done(Exception):
        pass

    def draw(sim, obs, info):
        out_ = agent.last_output
        if not wanted or out_ is None or out_.keep is None or info.t_s + 1e-6 < wanted[0]:
            return
        wanted.pop(0)
        keep = np.asarray(out_.keep, bool)
        lead = largest_blob(keep)
        image = seen["image"]
        size = (image.shape[1], image.shape[0])
        up = lambda m: cv2.resize(m.astype(np.uint8), size, interpolation=cv2.INTER_NEAREST).astype(bool)  # noqa: E731
        img = mask_overlay(mask_overlay(image, up(lead)), up(keep & ~lead), colour=OTHER_CELLS_RGB)
        net = straight_gap_m(float(out_.lead_pose[0]), float(out_.lead_pose[1]))
        panels.append(label(img, f"{info.t_s:.2f} s: gap {info.gap_m:.2f} m, network {net:.2f} m, cells "
                                 f"{int(lead.sum())} + {int((keep & ~lead).sum())}"))
        if not wanted:
            raise Done

    try:
        run_episode(agent, scenario, seed, frame_callback=draw)
    except Done:
        pass
    if not panels:
        raise SystemExit(f"no frame drawn: {scenario} seed {seed} ended before {times_s[0]} s")
    print("wrote", write_png(out, grid([[p] for p in panels])))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("traces", nargs="*")
    ap.add_argument("--cells", type=int, default=5, help="a second blob: at least this many cells outside the largest")
    ap.add_argument("--checkpoint", default=None, help="default: the shipped file (its gap calibration, its network)")
    ap.add_argument("--picture", nargs="+", metavar="ARG", help="SCENARIO SEED T [T ...]: draw the mask at these times")
    ap.add_argument("--onnx", default=None, help="with --picture: the checkpoint's export directory")
    ap.add_argument("--out", default="second_blob.png", help="with --picture: the PNG to write")
    args = ap.parse_args()

    from fisheye_follow.model.shipped import shipped_checkpoint

    checkpoint = args.checkpoint or shipped_checkpoint()
    if args.picture:
        if len(args.picture) < 3:
            ap.error("--picture needs SCENARIO SEED and at least one time")
        scenario, seed, *times = args.picture
        picture(checkpoint, args.onnx, scenario, int(seed), [float(t) for t in times], args.out)
        return
    if not args.traces:
        ap.error("give traces, or --picture")
    from fisheye_follow.agents.e2e import checkpoint_supervisor

    sup = checkpoint_supervisor(checkpoint)
    gap_errors(args.traces, args.cells, sup.net_gap_scale, sup.net_gap_offset_m)


if __name__ == "__main__":
    main()
