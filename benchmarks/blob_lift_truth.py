"""Whether the blob the network lifts is the lead: the lift modes against the simulator's lead mask.

The e2e agent (a checkpoint on onnxruntime, one thread, the settings of ``--supervisor-config``, which sets
``lift_blob``) drives each SCENARIO:SEED closed loop. At every step whose mask held more than one blob
(the lift left cells out), the lifted and the left-out cells are compared with the true lead's cells at
the feature resolution (a cell is the lead's when more than ``--fraction`` of its pixels see the lead).
Printed per run: the steps, the steps the lift left cells out, those where it left lead cells out, and
those where it lifted no lead cell at all (it lifted another blob instead of the lead).

    .venv/bin/python benchmarks/blob_lift_truth.py --supervisor-config configs/supervisor/tracked_blob.yaml \\
        narrow:0 narrow:1 route_dusk:0 [--onnx DIR] [--checkpoint C]
"""

from __future__ import annotations

import argparse

import numpy as np


def lead_cells(lead_mask: np.ndarray, shape_hw: tuple[int, int], fraction: float) -> np.ndarray:
    """``(H, W)`` bool pixel mask of the lead -> ``(Hf, Wf)`` bool: cells more than ``fraction`` lead."""
    import cv2

    area = cv2.resize(lead_mask.astype(np.float32), (shape_hw[1], shape_hw[0]), interpolation=cv2.INTER_AREA)
    return area > fraction


def run(agent, scenario: str, seed: int, fraction: float) -> dict:
    import torch

    from fisheye_follow.eval.closed_loop import run_episode

    engine = agent.engine
    inner = engine.keep_filter
    seen = {}

    def recording_filter(keep: torch.Tensor) -> torch.Tensor:  # the mask before and after the lift's choice
        lifted = inner(keep)
        seen["whole"], seen["lifted"] = keep[0].numpy().copy(), lifted[0].numpy().copy()
        return lifted

    engine.keep_filter = recording_filter
    counts = {"steps": 0, "left_out": 0, "lead_left_out": 0, "no_lead_lifted": 0, "collision": None}
    last_frame = {}

    def check(sim, obs, info):
        frame = last_frame.get("f")  # the frame the agent's last step saw
        last_frame["f"] = info.frame
        if frame is None or "whole" not in seen:
            return
        counts["steps"] += 1
        whole, lifted = seen.pop("whole"), seen.pop("lifted")
        dropped = whole & ~lifted
        if not dropped.any():
            return
        lead = lead_cells(frame.lead_mask, whole.shape, fraction)
        counts["left_out"] += 1
        counts["lead_left_out"] += int((dropped & lead).any())
        counts["no_lead_lifted"] += int(not (lifted & lead).any())

    res = run_episode(agent, scenario, seed, render=True, frame_callback=check)
    counts["collision"] = res.metrics.collision
    return counts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", metavar="SCENARIO:SEED")
    ap.add_argument("--supervisor-config", required=True, help="settings with lift_blob: largest or tracked")
    ap.add_argument("--checkpoint", default=None, help="default: the shipped file")
    ap.add_argument("--onnx", default=None, help="the checkpoint's export directory")
    ap.add_argument("--fraction", type=float, default=0.2, help="a lead cell: more than this share of its pixels")
    args = ap.parse_args()
    import torch

    from fisheye_follow.agents.e2e import E2EAgent, load_supervisor_config
    from fisheye_follow.model.shipped import shipped_checkpoint
    from fisheye_follow.runtime.export import OrtBackend, ensure_onnx

    torch.set_num_threads(1)
    sup = load_supervisor_config(args.supervisor_config)
    if sup.lift_blob == "all":
        ap.error(f"{args.supervisor_config}: lift_blob is 'all', nothing is left out")
    ckpt = args.checkpoint or shipped_checkpoint()
    backend = OrtBackend(ensure_onnx(ckpt, args.onnx), threads=1)
    print(f"{args.supervisor_config} (lift_blob: {sup.lift_blob}), checkpoint {ckpt}")
    print("| run | steps | steps with cells left out | lead cells left out | no lead cell lifted | collision |")
    print("|---|---|---|---|---|---|")
    for spec in args.runs:
        scenario, seed = spec.rsplit(":", 1)
        c = run(E2EAgent(backend, supervisor=sup), scenario, int(seed), args.fraction)
        print(f"| {scenario} seed {seed} | {c['steps']} | {c['left_out']} | {c['lead_left_out']} | "
              f"{c['no_lead_lifted']} | {c['collision'] or '-'} |", flush=True)


if __name__ == "__main__":
    main()
