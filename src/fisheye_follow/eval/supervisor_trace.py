"""Step by step, what the e2e agent saw, estimated and commanded through one scenario, beside the
simulator's truth: the tool behind every supervisor trace in ``BENCHMARKS.md``.

    fisheye-follow trace --scenario brake_3.5 --seed 1 --from 15 --until 18 --out trace.json
"""

from __future__ import annotations

import math

import numpy as np

from ..agents.e2e import E2EAgent
from ..protocol import straight_gap_m
from ..sim.odometry import relative_pose
from .closed_loop import run_episode

# (field, header, format) of the printed table; the JSON rows hold these and a few more
COLUMNS = (("t_s", "t (s)", ".2f"), ("gap_m", "gap", ".2f"), ("ego_v_mps", "v", ".2f"),
           ("lead_v_mps", "lead v", ".2f"), ("e_lat_m", "e_lat", ".2f"), ("mask_cells", "cells", "d"),
           ("blob_cells", "blob", "d"), ("net_gap_m", "net gap", ".2f"), ("net_speed_mps", "net v", ".1f"),
           ("geometric_gap_m", "geo gap", ".2f"), ("range_rate_mps", "geo rate", ".1f"),
           ("gap_used_m", "gap used", ".2f"), ("accel_mps2", "a", ".2f"), ("lost_close", "lost close", ""),
           ("standing_close", "standing", ""))


class _Until(Exception):
    pass


def trace_episode(agent: E2EAgent, scenario: str, seed: int, until_s: float | None = None) -> list[dict]:
    """One row per step (``DT_S``) until the episode ends or ``until_s``: the truth (gap, speeds, the ego's
    actual acceleration and heading, e_lat), the network's outputs (mask cells, lead pose, speed and
    gap, the last waypoint) and :meth:`~fisheye_follow.agents.e2e.E2EAgent.supervisor_state`. The lead's
    true pose in the ego frame (``lead_x_m``, ``lead_y_m``, ``lead_yaw_rad``: rear axle to rear axle, yaw
    relative to the ego's) sits beside the network's (``net_x_m``, ``net_y_m``, ``net_yaw_rad``)."""
    rows: list[dict] = []

    def record(sim, obs, info):
        out = agent.last_output
        x_m, y_m, yaw = (float(v) for v in out.lead_pose) if out.lead_pose is not None else (math.nan,) * 3
        ego, lead = info.ego, info.lead
        true_x, true_y, true_yaw = relative_pose((ego.x_m, ego.y_m, ego.yaw_rad), (lead.x_m, lead.y_m, lead.yaw_rad))
        rows.append({"t_s": info.t_s, "gap_m": info.gap_m, "ego_v_mps": info.ego.v_mps,
                     "ego_accel_mps2": info.ego.accel_mps2, "ego_yaw_rad": info.ego.yaw_rad,
                     "lead_v_mps": info.lead.v_mps, "e_lat_m": info.e_lat_m, "mask_cells": int(out.mask_cells),
                     "lead_x_m": true_x, "lead_y_m": true_y, "lead_yaw_rad": true_yaw,
                     "net_x_m": x_m, "net_y_m": y_m, "net_yaw_rad": yaw, "net_gap_m": straight_gap_m(x_m, y_m),
                     "net_speed_mps": float(out.lead_speed_mps) if out.lead_speed_mps is not None else math.nan,
                     "waypoint_end_m": None if out.waypoints is None else [float(v) for v in out.waypoints[-1]],
                     **agent.supervisor_state(), "interventions": dict(agent.interventions)})
        if until_s is not None and info.t_s >= until_s - 1e-9:
            raise _Until

    try:
        run_episode(agent, scenario, seed, render=True, frame_callback=record)
    except _Until:
        pass
    return rows


def format_trace(rows: list[dict], from_s: float = 0.0, every_s: float = 0.5) -> str:
    """A markdown table of the rows from ``from_s`` on, one every ``every_s`` (every step: 0), and
    every step where the car braked harder than 2.5 m/s^2."""
    def cell(v, fmt):
        if v is None or (isinstance(v, float) and not np.isfinite(v)):
            return "-"
        return ("yes" if v else "") if isinstance(v, bool) else format(v, fmt)

    lines = ["| " + " | ".join(h for _, h, _ in COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    next_t = from_s
    for r in rows:
        if r["t_s"] < from_s - 1e-9:
            continue
        due = r["t_s"] >= next_t - 1e-9
        if due or (r["accel_mps2"] is not None and r["accel_mps2"] < -2.5):
            lines.append("| " + " | ".join(cell(r[k], f) for k, _, f in COLUMNS) + " |")
        if due:
            next_t = r["t_s"] + every_s
    return "\n".join(lines)
