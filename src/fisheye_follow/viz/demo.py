"""`fisheye-follow demo`: the project's main job.

Runs closed-loop following in the simulator on the paper's route and the braking scenario, prints
the following-error table and writes trajectory and error plots and a fisheye video per scenario.
Until the trained end-to-end checkpoint ships (the model issue), the agent is the privileged
expert — the upper bound the camera-only network is measured against.
"""

from __future__ import annotations

from pathlib import Path

from ..agents.expert import ExpertAgent
from ..eval.closed_loop import run_episode
from ..eval.plots import plot_time_series, plot_trajectories
from .frames import VideoWriter, depth_colour, grid, label, mask_overlay

DEMO_SCENARIOS = ("route", "brake_3.5")


def run_demo(out_dir, scenarios=DEMO_SCENARIOS, seed: int = 0, video_s: float = 30.0) -> int:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in scenarios:
        agent = ExpertAgent()
        video = VideoWriter(out / f"{name}.mp4")
        n_video = int(video_s / 0.05)

        def on_frame(sim, obs, info, video=video, name=name):
            if sim.steps <= n_video and info.frame is not None:
                f = info.frame
                video.write(grid([[label(f.rgb, f"{name} t={sim.t:.1f}s v={info.ego.v_mps:.1f} m/s "
                                         f"gap={info.gap_m:.1f} m"), depth_colour(f.depth_m),
                                   mask_overlay(f.rgb, f.lead_mask)]]))

        res = run_episode(agent, name, seed, render=True, frame_callback=on_frame, progress=True)
        video.close()
        plot_trajectories(res, out / f"{name}_trajectory.png")
        plot_time_series(res, out / f"{name}_errors.png")
        m = res.metrics
        rows.append((name, m))
    lines = ["| scenario | avg long (m) | max long (m) | avg lat (m) | max lat (m) | UJ/km | PBD (m) | collision |",
             "|---|---|---|---|---|---|---|---|"]
    for name, m in rows:
        pbd = "-" if m.pbd_m is None else f"{m.pbd_m:.2f}"
        lines.append(f"| {name} | {m.avg_long_m:.2f} | {m.max_long_m:.2f} | {m.avg_lat_m:.2f} | {m.max_lat_m:.2f} "
                     f"| {m.uj_per_km:.1f} | {pbd} | {m.collision or 'none'} |")
    table = "\n".join(lines)
    (out / "results.md").write_text("# Demo: expert closed loop\n\n" + table + "\n")
    print(table)
    print(f"\nreport: {out.resolve()} (results.md, *_trajectory.png, *_errors.png, *.mp4)")
    return 0
