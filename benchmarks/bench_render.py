"""Renderer speed against one EfficientNet-B0 forward pass, measured side by side in one run.

For each resolution: the median wall time of rendering frames of the `route` scenario while the
expert drives it (render only: the simulation step is excluded), and the median time of one
EfficientNet-B0 feature extraction (``extract_endpoints``, batch 1, fp32, no grad) on an image of
the same size. Prints a Markdown table; the numbers go into BENCHMARKS.md.

    .venv/bin/python benchmarks/bench_render.py [--frames 60] [--full-frames 8]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import torch
from efficientnet_pytorch import EfficientNet

from fisheye_follow.agents.expert import ExpertAgent
from fisheye_follow.camera.default import DEFAULT_IMAGE_SIZE
from fisheye_follow.sim.scenario import build_world, get_scenario
from fisheye_follow.sim.simulation import SimConfig, Simulation


def time_render(size, frames, warm=3, scenario="route", seed=0):
    world = build_world(get_scenario(scenario), seed)
    sim = Simulation(world, config=SimConfig(image_size=size, render=False))
    from fisheye_follow.sim.ground_raster import GroundRaster
    from fisheye_follow.sim.renderer import FisheyeRenderer
    renderer = FisheyeRenderer(sim.rig, GroundRaster(world.ground, seed=seed))
    agent = ExpertAgent()
    obs = sim.reset()
    times = []
    for k in range(frames + warm):
        for _ in range(4):  # move on 0.2 s between rendered frames
            obs, _, _ = sim.step(agent.step(obs))
        shapes = sim.scene_shapes()
        t0 = time.perf_counter()
        renderer.render(sim.ego.pose, shapes, sim.lighting)
        if k >= warm:
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


def time_backbone(size, reps):
    torch.manual_seed(0)
    net = EfficientNet.from_name("efficientnet-b0").eval()
    x = torch.randn(1, 3, size[1], size[0])
    times = []
    with torch.no_grad():
        net.extract_endpoints(x)
        for _ in range(reps):
            t0 = time.perf_counter()
            net.extract_endpoints(x)
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--full-frames", type=int, default=8)
    args = ap.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, torch threads {torch.get_num_threads()}")
    print("| resolution | render (ms, median) | render fps | B0 forward (ms, median) | render / B0 |")
    print("|---|---|---|---|---|")
    for size, n in ((DEFAULT_IMAGE_SIZE, args.frames), ((1920, 1080), args.full_frames)):
        r = time_render(size, n)
        b = time_backbone(size, max(3, n // 4))
        print(f"| {size[0]}x{size[1]} | {1e3 * r:.1f} | {1 / r:.0f} | {1e3 * b:.1f} | {r / b:.3f} |")


if __name__ == "__main__":
    main()
