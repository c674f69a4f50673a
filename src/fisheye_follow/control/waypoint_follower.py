"""From 10 planned waypoints to steering and acceleration (the e2e and multi-stage agents' controller).

Lateral: pure pursuit on the waypoint polyline (starting at the rear axle, (0, 0)) with the
speed-dependent look-ahead of :func:`~fisheye_follow.control.pure_pursuit.lookahead_m`, from the
pose predicted over the actuation delay.
Longitudinal: the speed the waypoints imply (spacing / 0.3 s) a little ahead, and its rate of change
as feed-forward, plus feedback on the measured speed; then the actuator limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..protocol import ACTUATOR_LIMITS, EGO_CAR, WAYPOINT_DT_S
from ..sim.vehicle_dynamics import Command
from .pure_pursuit import lookahead_m, pure_pursuit_steer, target_on_path


@dataclass(frozen=True)
class WaypointFollowerConfig:
    speed_gain: float = 1.2  # 1/s, feedback on the speed error
    accel_ff: float = 0.7  # share of the planned acceleration fed forward
    delay_s: float = 0.2  # latency + lag, for the lateral prediction
    stop_speed_mps: float = 0.25  # planned speeds below this mean "stand still"
    speed_horizon: int = 2  # use the speed implied by the first k waypoint segments


def implied_speeds(waypoints_ego: np.ndarray, dt_s: float = WAYPOINT_DT_S) -> np.ndarray:
    """Speeds ``(K,)`` of the segments from the rear axle through the waypoints."""
    pts = np.concatenate([np.zeros((1, 2)), np.asarray(waypoints_ego, np.float64)])
    return np.linalg.norm(np.diff(pts, axis=0), axis=1) / dt_s


class WaypointFollower:
    def __init__(self, config: WaypointFollowerConfig = WaypointFollowerConfig()):
        self.cfg = config

    def command(self, waypoints_ego: np.ndarray, v_mps: float, yaw_rate_radps: float = 0.0,
                steer_path_ego: np.ndarray | None = None) -> Command:
        """``waypoints_ego (K, 2)``: the plan; ``steer_path_ego (M, 2)``: a polyline to steer on instead
        of the plan's (which starts at the rear axle), ordered along the direction of travel."""
        wp = np.asarray(waypoints_ego, np.float64)
        c = self.cfg
        speeds = implied_speeds(wp)
        v_target = float(np.mean(speeds[:c.speed_horizon]))
        a_plan = float((speeds[c.speed_horizon] - speeds[0]) / (c.speed_horizon * WAYPOINT_DT_S)) \
            if len(speeds) > c.speed_horizon else 0.0
        if v_target < c.stop_speed_mps:
            accel = min(-1.0, c.speed_gain * (0.0 - v_mps))
        else:
            accel = c.accel_ff * a_plan + c.speed_gain * (v_target - v_mps)
        accel = float(np.clip(accel, ACTUATOR_LIMITS.accel_min_mps2, ACTUATOR_LIMITS.accel_max_mps2))
        # lateral: pure pursuit from the pose predicted over the delay (constant yaw rate)
        d = v_mps * c.delay_s
        dyaw = yaw_rate_radps * c.delay_s
        px, py = d * math.cos(0.5 * dyaw), d * math.sin(0.5 * dyaw)
        cs, sn = math.cos(dyaw), math.sin(dyaw)
        along = np.concatenate([np.zeros((1, 2)), wp]) if steer_path_ego is None else np.asarray(steer_path_ego)
        rel = along - [px, py]
        path = np.stack([cs * rel[:, 0] + sn * rel[:, 1], -sn * rel[:, 0] + cs * rel[:, 1]], 1)
        target = target_on_path(path, lookahead_m(max(v_mps, v_target)))
        steer = 0.0 if target is None or np.hypot(*target) < 0.3 else pure_pursuit_steer(target, EGO_CAR.wheelbase_m)
        steer = float(np.clip(steer, -ACTUATOR_LIMITS.steer_max_rad, ACTUATOR_LIMITS.steer_max_rad))
        return Command(accel_mps2=accel, steer_rad=steer)
