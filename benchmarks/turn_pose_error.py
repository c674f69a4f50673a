"""The network's lead pose against the truth in closed loop, by how far the lead is turned from the ego.

Each scenario and seed is driven by the e2e agent (the shipped file and its settings unless
``--checkpoint`` / ``--supervisor-config``) with the supervisor trace, whose rows hold the network's lead
pose and the true one in the ego frame. The frames with a network pose are binned by the true relative
yaw |lead yaw - ego yaw|; per bin: frames, the range error (the network's rear-axle range minus the true
one, mean and mean |error|), the relative yaw as the network reads it and as it is (mean of the
magnitudes), and the metric's e_long (mean |e_long|).

    .venv/bin/python benchmarks/turn_pose_error.py --scenarios right_angle u_turn roundabout --seeds 1 \\
        --backend onnxruntime --onnx out/onnx_ship42 --threads 1
"""

from __future__ import annotations

import argparse
import math

import numpy as np

YAW_BINS_DEG = ((0.0, 10.0), (10.0, 30.0), (30.0, 50.0), (50.0, 180.0))


def pose_rows(rows: list[dict]) -> np.ndarray:
    """``(F, 5)`` from trace rows with a network pose: true range, network range (m), true and network
    relative yaw (rad), e_long (m)."""
    from fisheye_follow.protocol import FOLLOWING_POLICY

    out = [(math.hypot(r["lead_x_m"], r["lead_y_m"]), math.hypot(r["net_x_m"], r["net_y_m"]), r["lead_yaw_rad"],
            r["net_yaw_rad"], r["gap_m"] - FOLLOWING_POLICY.desired_gap_m(r["ego_v_mps"]))
           for r in rows if np.isfinite(r["net_x_m"])]
    return np.array(out, np.float64).reshape(-1, 5)


def table(data: np.ndarray) -> str:
    lines = ["| true relative yaw | frames | range error: mean / mean abs (m) | relative yaw: network / true (deg) "
             "| mean abs e_long (m) |", "|---|---|---|---|---|"]
    yaw_deg = np.degrees(np.abs(data[:, 2]))
    for lo, hi in YAW_BINS_DEG + ((0.0, 180.0),):
        d = data[(yaw_deg >= lo) & (yaw_deg < hi)]
        if not len(d):
            continue
        err = d[:, 1] - d[:, 0]
        name = "all" if (lo, hi) == (0.0, 180.0) else f"{lo:.0f}-{hi:.0f} deg"
        lines.append(f"| {name} | {len(d)} | {err.mean():+.3f} / {np.abs(err).mean():.3f} | "
                     f"{np.degrees(np.abs(d[:, 3])).mean():.1f} / {np.degrees(np.abs(d[:, 2])).mean():.1f} | "
                     f"{np.abs(d[:, 4]).mean():.2f} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", default=None, help="default: the shipped network")
    ap.add_argument("--supervisor-config", default=None)
    ap.add_argument("--scenarios", nargs="+", default=["right_angle", "u_turn", "route"])
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--backend", default="onnxruntime", choices=("torch", "onnxruntime"))
    ap.add_argument("--onnx", default=None, help="export directory for onnxruntime (exported there when empty)")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()

    import torch

    from fisheye_follow.agents.e2e import load_e2e_agent, read_supervisor_fields
    from fisheye_follow.eval.supervisor_trace import trace_episode
    from fisheye_follow.model.shipped import SHIPPED_CHECKPOINT

    torch.set_num_threads(args.threads)  # (the onnxruntime session takes the same count)
    sup = read_supervisor_fields(args.supervisor_config) if args.supervisor_config else True
    agent = load_e2e_agent(args.checkpoint or SHIPPED_CHECKPOINT, supervisor=sup, backend=args.backend,
                           onnx_dir=args.onnx)
    every = []
    for scenario in args.scenarios:
        per = [pose_rows(trace_episode(agent, scenario, seed)) for seed in range(args.seeds)]
        every.extend(per)
        print(f"\n### {scenario} (seeds 0-{args.seeds - 1})\n\n{table(np.concatenate(per))}", flush=True)
    print(f"\n### all\n\n{table(np.concatenate(every))}")


if __name__ == "__main__":
    main()
