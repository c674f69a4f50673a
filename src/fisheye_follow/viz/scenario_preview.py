"""`fisheye-follow render`: drive a scenario with the expert and write what the camera saw.

Outputs in ``out_dir``: ``strip.png`` (frames at evenly spaced times: RGB, depth colour map, lead
mask overlay with the expert's planned waypoints), ``topdown.png`` (the world with the lead's path in
yellow and the ego's in green), ``video.mp4`` (RGB | depth | mask side by side) and ``summary.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..agents.expert import ExpertAgent
from ..camera.default import DEFAULT_IMAGE_SIZE
from ..protocol import DT_S
from ..sim.scenario import build_world, get_scenario
from ..sim.simulation import SimConfig, Simulation
from .frames import VideoWriter, depth_colour, draw_waypoints, grid, label, mask_overlay, write_png


def render_scenario(name: str, seed: int, out_dir, strip_frames: int = 6, video_s: float = 20.0,
                    duration_s: float | None = None, image_size=DEFAULT_IMAGE_SIZE, progress: bool = True) -> dict:
    from tqdm import tqdm

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    world = build_world(get_scenario(name), seed)
    sim = Simulation(world, config=SimConfig(image_size=tuple(image_size)))
    agent = ExpertAgent()
    total = world.duration_s if duration_s is None else min(world.duration_s, duration_s)
    n_steps = int(round(total / DT_S))
    strip_steps = set(np.linspace(0, n_steps - 1, strip_frames).round().astype(int).tolist())
    video_steps = int(round(video_s / DT_S))
    strip, ego_xy, lead_xy = [], [], []
    obs = sim.reset()
    with VideoWriter(out / "video.mp4", fps=1.0 / DT_S) as video, \
            tqdm(total=n_steps, unit="step", desc=f"render {name}", disable=not progress) as bar:
        for k in range(n_steps):
            info = sim.last_info
            f = info.frame
            ego_xy.append(info.ego.pose[:2])
            lead_xy.append(info.lead.pose[:2])
            if k in strip_steps or k < video_steps:
                depth = depth_colour(f.depth_m)
                over = mask_overlay(f.rgb, f.lead_mask)
                if k in strip_steps:
                    planned = draw_waypoints(over, sim.rig, agent.plan(obs.privileged))
                    strip.append([label(f.rgb, f"t={sim.t:.1f}s"), depth, label(planned, "lead mask + plan")])
                if k < video_steps:
                    video.write(grid([[label(f.rgb, f"{name} t={sim.t:.1f}s v={info.ego.v_mps:.1f}m/s"), depth,
                                       over]]))
            obs, info, done = sim.step(agent.step(obs))
            bar.update(1)
            if done:
                break
    cols = [list(r) for r in zip(*strip)]  # rows: rgb, depth, mask
    write_png(out / "strip.png", grid(cols))
    from ..sim.topdown import plot_world_topdown

    plot_world_topdown(world, out / "topdown.png",
                       tracks=[(np.asarray(lead_xy), "#ffd21f", "lead"), (np.asarray(ego_xy), "#20e040", "ego")])
    summary = {"scenario": name, "seed": seed, "steps": sim.steps, "t_s": sim.t, "collision": sim.collision,
               "files": {k: str(out / f) for k, f in (("strip", "strip.png"), ("topdown", "topdown.png"),
                                                      ("video", "video.mp4"))}}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return summary
