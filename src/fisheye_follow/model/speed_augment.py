"""Counterfactual ego-speed augmentation of the plan labels (against the inertia problem).

A planner that sees the ego's own speed learns the shortcut "keep driving at this speed": in expert
data the ego almost always drives at the lead's speed, so the speed input explains most of the plan
and the gap and the lead's speed are ignored. In closed loop such a planner never catches up with a
lead that pulls away.

The augmentation breaks the shortcut. The ego speed a sample feeds the planner is offset by ``dv``
and the label is re-planned for that counterfactual state: the same gap, the same lead, the ego at
``v + dv``. Only the longitudinal roll-out changes (:func:`fisheye_follow.agents.expert.plan_distances_m`);
the new distances are placed along the path of the original label. The images stay valid: with
every feature but the lead's masked away, and the history warped with the real odometry, the ego's
speed is not visible in the fused BEV; it enters only through the speed input.
"""

from __future__ import annotations

import numpy as np

from ..agents.expert import plan_distances_m

MIN_PATH_M = 0.5  # a label shorter than this has no path direction: the ego frame's x axis is used


def place_along_label(waypoints_ego: np.ndarray, dists_m: np.ndarray, new_dists_m: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``new_dists_m`` (K,) on the label path ``waypoints_ego`` (K, 2), whose
    waypoints lie at ``dists_m`` (K,) from the ego (the origin, at 0 m). Beyond the last waypoint
    the path goes straight on along its last direction."""
    pts = np.vstack([[0.0, 0.0], np.asarray(waypoints_ego, np.float64)])
    s = np.concatenate([[0.0], np.maximum.accumulate(np.asarray(dists_m, np.float64))])
    if s[-1] < MIN_PATH_M:
        return np.stack([new_dists_m, np.zeros_like(new_dists_m)], 1)
    keep = np.concatenate([[True], np.diff(s) > 1e-6])  # a strictly increasing abscissa
    pts, s = pts[keep], s[keep]
    tail = pts[-1] - pts[-2]
    tail = tail / max(np.linalg.norm(tail), 1e-9)
    q = np.asarray(new_dists_m, np.float64)
    out = np.stack([np.interp(q, s, pts[:, 0]), np.interp(q, s, pts[:, 1])], 1)
    beyond = q > s[-1]
    out[beyond] = pts[-1] + (q[beyond] - s[-1])[:, None] * tail
    return out


def replan_for_speed(waypoints_ego: np.ndarray, gap_m: float, v_mps: float, accel_cmd_mps2: float,
                     v_lead_mps: float, a_lead_mps2: float, dv_mps: float) -> np.ndarray:
    """The expert's plan ``(K, 2)`` had the ego driven at ``v_mps + dv_mps`` (at least 0) instead."""
    d0 = plan_distances_m(gap_m, v_mps, accel_cmd_mps2, v_lead_mps, a_lead_mps2)
    d1 = plan_distances_m(gap_m, max(0.0, v_mps + dv_mps), accel_cmd_mps2, v_lead_mps, a_lead_mps2)
    return place_along_label(waypoints_ego, d0, d1).astype(np.float32)


def augment_speeds(vec: dict, frames: list[int], odom_speed_mps: np.ndarray, waypoints_ego: np.ndarray,
                   std_mps: float, prob: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Per sample, with probability ``prob``: offset the speed input by ``N(0, std_mps)`` and re-plan
    its label. ``vec`` holds an episode's vectors; returns new ``(odom speeds (M,), waypoints (M, K, 2))``."""
    speeds = np.array(odom_speed_mps, np.float32, copy=True)
    wps = np.array(waypoints_ego, np.float32, copy=True)
    for i, k in enumerate(frames):
        if rng.random() >= prob:
            continue
        v = float(vec["ego_speed_mps"][k])
        dv = max(float(rng.normal(0.0, std_mps)), -v)  # the counterfactual ego does not reverse
        speeds[i] = max(0.0, speeds[i] + dv)
        wps[i] = replan_for_speed(wps[i], float(vec["gap_m"][k]), v, float(vec["command_expert"][k][0]),
                                  float(vec["lead_speed_mps"][k]), float(vec["lead_accel_mps2"][k]), dv)
    return speeds, wps
