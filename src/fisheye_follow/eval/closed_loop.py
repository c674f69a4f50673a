"""Run one agent on one scenario in closed loop and record what the metrics and pictures need."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..camera.default import DEFAULT_IMAGE_SIZE
from ..protocol import DT_S
from ..sim.scenario import build_world, get_scenario
from ..sim.simulation import SimConfig, Simulation
from .metrics import EpisodeMetrics, episode_metrics

SERIES = ("t_s", "ego_x", "ego_y", "ego_yaw", "ego_v", "ego_a", "ego_yaw_rate", "lead_x", "lead_y", "lead_v",
          "gap_m", "e_long_m", "e_lat_m")


@dataclass
class EpisodeResult:
    agent: str
    scenario: str
    seed: int
    metrics: EpisodeMetrics
    series: dict[str, np.ndarray]
    response_time_s: np.ndarray  # wall time of agent.step per frame
    tags: list[str] = field(default_factory=list)


def run_episode(agent, scenario: str, seed: int, image_size=DEFAULT_IMAGE_SIZE, render: bool | None = None,
                frame_callback=None, progress: bool = False) -> EpisodeResult:
    """Drive ``scenario`` with ``agent`` until it ends or something collides.

    Non-privileged agents get observations without the privileged block. ``render`` defaults to
    whether the agent needs images (privileged agents do not). ``frame_callback(sim, obs, info)``
    is called each step (for videos). An agent with a ``seed_episode(seed)`` method (the rule-based
    baseline's simulated sensor) gets the scenario seed before its ``reset``.
    """
    from tqdm import tqdm

    world = build_world(get_scenario(scenario), seed)
    needs_images = not getattr(agent, "privileged", False)
    do_render = needs_images if render is None else render
    sim = Simulation(world, config=SimConfig(image_size=tuple(image_size), render=do_render))
    if hasattr(agent, "seed_episode"):  # agents with noise of their own draw it from the scenario seed
        agent.seed_episode(seed)
    agent.reset()
    obs = sim.reset()
    rows = {k: [] for k in SERIES}
    rts = []
    n_steps = int(round(world.duration_s / DT_S))
    yaw_prev = sim.ego.yaw_rad
    with tqdm(total=n_steps, unit="step", desc=f"{agent.name} {scenario} seed {seed}", disable=not progress,
              leave=False) as bar:
        done = False
        info = sim.last_info
        while not done:
            if not getattr(agent, "privileged", False):
                obs.privileged = None
            t0 = time.perf_counter()
            cmd = agent.step(obs)
            rts.append(time.perf_counter() - t0)
            obs, info, done = sim.step(cmd)
            ego, lead = info.ego, info.lead
            for k, v in (("t_s", info.t_s), ("ego_x", ego.x_m), ("ego_y", ego.y_m), ("ego_yaw", ego.yaw_rad),
                         ("ego_v", ego.v_mps), ("ego_a", ego.accel_mps2),
                         ("ego_yaw_rate", (ego.yaw_rad - yaw_prev) / DT_S), ("lead_x", lead.x_m),
                         ("lead_y", lead.y_m), ("lead_v", lead.v_mps), ("gap_m", info.gap_m),
                         ("e_long_m", info.e_long_m), ("e_lat_m", info.e_lat_m)):
                rows[k].append(v)
            yaw_prev = ego.yaw_rad
            if frame_callback is not None:
                frame_callback(sim, obs, info)
            bar.update(1)
    s = {k: np.asarray(v, np.float64) for k, v in rows.items()}
    m = episode_metrics(s["t_s"], s["e_long_m"], s["e_lat_m"], s["gap_m"], s["ego_v"], s["ego_a"],
                        s["ego_yaw_rate"], s["lead_v"], sim.collision)
    return EpisodeResult(agent=agent.name, scenario=scenario, seed=seed, metrics=m, series=s,
                         response_time_s=np.asarray(rts), tags=list(getattr(world, "tags", [])))
