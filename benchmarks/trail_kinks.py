"""Kinks in the lead's trail the e2e agent steers on, and what averaging the trail does to the steering.

Drives the agent (the shipped file, or ``--checkpoint``; onnxruntime on one thread) through a scenario
until ``--until`` and, at every step inside the ``--window`` spans, keeps the trail it steers on (ego
frame), its plan and the car's speed and yaw rate. For each step it prints the trail's largest sideways
step between neighbouring kept points (a kink; m) within the first 8 m ahead; then, replaying the
follower on the recorded states along the agent's own steer path with the trail averaged over each
``--smooth`` length (``trail_smooth_m``; 0: as kept), the largest change per second of the lateral
acceleration the steering asks, ``v^2 tan(steer) / wheelbase`` (m/s^3), per span. The
replay is open loop: the car's states are the recorded run's, so it shows what each trail asks of the
steering there, not where a run with it would go.

    .venv/bin/python benchmarks/trail_kinks.py --scenario route --seed 0 --until 242.5 \\
        --window 75.5 76.5 --window 241.0 242.5 --smooth 0 2 3 4 --onnx out/onnx_ship37

``--supervisor-config`` replaces single fields of the checkpoint's settings (to replay the settings
shipped before session 37, run the file as it was then: ``--checkpoint``).
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from fisheye_follow.agents.e2e import load_e2e_agent, read_supervisor_fields
from fisheye_follow.eval.supervisor_trace import trace_episode
from fisheye_follow.model.shipped import shipped_checkpoint
from fisheye_follow.protocol import EGO_CAR


def largest_sideways_step(trail: np.ndarray, ahead_m: float = 8.0) -> float:
    """The largest |dy| between neighbouring points of ``trail (M, 2)`` (ego frame) with x in [0, ahead_m]."""
    near = (trail[:-1, 0] >= 0.0) & (trail[:-1, 0] <= ahead_m)
    dy = np.abs(np.diff(trail[:, 1]))[near]
    return float(dy.max()) if dy.size else 0.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", required=True)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--until", type=float, required=True)
    ap.add_argument("--window", type=float, nargs=2, action="append", required=True, metavar=("T0", "T1"))
    ap.add_argument("--smooth", type=float, nargs="+", default=[0.0, 2.0, 3.0, 4.0])
    ap.add_argument("--checkpoint", default=None)
    ap.add_argument("--onnx", default=None, help="an export of the checkpoint (exported here when missing)")
    ap.add_argument("--supervisor-config", default=None,
                    help="YAML of SupervisorConfig fields replacing the checkpoint's own (configs/supervisor/)")
    args = ap.parse_args()
    import torch

    torch.set_num_threads(1)
    sup = read_supervisor_fields(args.supervisor_config) if args.supervisor_config else True
    agent = load_e2e_agent(args.checkpoint or shipped_checkpoint(), backend="onnxruntime", onnx_dir=args.onnx,
                           supervisor=sup)
    steps = []
    step = agent.step

    def recording(obs):
        cmd = step(obs)
        trail = agent._recent_trail(obs.odometry.pose_odom)
        out = agent.last_output
        if any(a <= obs.t_s <= b for a, b in args.window) and trail is not None and out.waypoints is not None:
            steps.append((obs.t_s, float(obs.odometry.speed_mps), float(obs.odometry.yaw_rate_radps),
                          np.array(trail), np.array(out.waypoints), cmd.steer_rad))
        return cmd

    agent.step = recording
    trace_episode(agent, args.scenario, args.seed, until_s=args.until)
    t = np.array([s[0] for s in steps])
    v = np.array([s[1] for s in steps])
    print("| t (s) | v (m/s) | steer (rad) | largest sideways step within 8 m (m) |\n|---|---|---|---|")
    for s in steps:
        print(f"| {s[0]:.2f} | {s[1]:.2f} | {s[5]:+.3f} | {largest_sideways_step(s[3]):.2f} |")
    print("\n| trail averaged over (m) | " + " | ".join(f"{a:.1f}-{b:.1f} s" for a, b in args.window) +
          " |\n|---|" + "---|" * len(args.window))
    for w in args.smooth:
        agent.sup = replace(agent.sup, trail_smooth_m=w)  # the agent's own steer path, averaged over w
        steer = [agent.follower.command(wp, speed, yaw_rate, agent._steer_path(wp, trail)).steer_rad
                 for _, speed, yaw_rate, trail, wp, _ in steps]
        a_lat = v ** 2 * np.tan(np.array(steer)) / EGO_CAR.wheelbase_m
        cells = []
        for a, b in args.window:
            m = (t >= a) & (t <= b)
            cells.append(f"{np.abs(np.diff(a_lat[m]) / np.diff(t[m])).max():.2f}" if m.sum() > 1 else "-")
        print(f"| {w:.1f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
