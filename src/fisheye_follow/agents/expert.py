"""The privileged expert: follows the lead's driven path and holds the gap policy.

It knows the true lead state and the path the lead drove. Lateral: pure pursuit on the lead's
driven path from the ego pose predicted over the actuation delay. Longitudinal: the gap law of
:mod:`fisheye_follow.control.longitudinal`, jerk-limited for comfort except when braking for safety.

It also produces the planned-trajectory label of the dataset: 10 waypoints, 0.3 s apart, in the
current ego frame (:meth:`ExpertAgent.plan`), from a 3 s roll-out of the same longitudinal law with
the lead's acceleration predicted to fade, placed along the path the lead drove and will drive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..control.longitudinal import GapControllerGains, advance_gap, gap_policy_accel, jerk_limited
from ..control.pure_pursuit import lookahead_m, pure_pursuit_steer, target_on_path
from ..protocol import ACTUATOR_LIMITS, DT_S, EGO_CAR, FOLLOWING_POLICY, LEAD_CAR, N_WAYPOINTS, WAYPOINT_DT_S
from ..sim.odometry import inverse_transform_points
from ..sim.vehicle_dynamics import Command, VehicleState
from .base import Observation, PrivilegedInfo


@dataclass(frozen=True)
class ExpertConfig:
    delay_s: float = 0.2  # latency (one frame) + most of the 0.15 s actuator lag, for the prediction
    path_behind_m: float = 2.0
    future_route_m: float = 30.0
    lead_accel_fade_s: float = 1.0  # time constant of the lead's acceleration in the plan's prediction
    gains: GapControllerGains = GapControllerGains()


def _predict_pose(ego: VehicleState, delay_s: float) -> tuple[float, float, float]:
    """Ego pose after ``delay_s`` on its current arc (constant speed and steering)."""
    ds = ego.v_mps * delay_s
    kappa = math.tan(ego.steer_rad) / EGO_CAR.wheelbase_m
    dyaw = ds * kappa
    if abs(dyaw) < 1e-6:
        dx, dy = ds, 0.0
    else:
        dx, dy = math.sin(dyaw) / kappa, (1 - math.cos(dyaw)) / kappa
    c, s = math.cos(ego.yaw_rad), math.sin(ego.yaw_rad)
    return ego.x_m + c * dx - s * dy, ego.y_m + s * dx + c * dy, ego.yaw_rad + dyaw


def plan_distances_m(gap_m: float, v_mps: float, accel_cmd_mps2: float, v_lead_mps: float, a_lead_mps2: float,
                     config: ExpertConfig = ExpertConfig()) -> np.ndarray:
    """The longitudinal part of the plan: ``(N_WAYPOINTS,)`` distances (m) the ego drives in
    ``WAYPOINT_DT_S``, 2 * ``WAYPOINT_DT_S``, ... seconds.

    A 1D roll-out: the ego under the gap law (jerk-limited from its current command unless braking
    for safety), the lead at its current acceleration fading with ``lead_accel_fade_s`` (speed
    changes are short manoeuvres) and never reversing.
    """
    decay = math.exp(-DT_S / config.lead_accel_fade_s)
    v, a_cmd, s, gap = v_mps, accel_cmd_mps2, 0.0, gap_m
    v_l, a_l = v_lead_mps, a_lead_mps2
    n_sub = int(round(WAYPOINT_DT_S / DT_S))
    dists = np.empty(N_WAYPOINTS)
    for k in range(N_WAYPOINTS):
        for _ in range(n_sub):
            a_t, safety = gap_policy_accel(gap, v, v_l, a_l, FOLLOWING_POLICY, config.gains)
            a_cmd = a_t if safety else jerk_limited(a_cmd, a_t, DT_S, config.gains.comfort_jerk_mps3)
            v, v_l, a_l, gap, ds = advance_gap(v, v_l, a_l, gap, a_cmd, DT_S, decay)
            s += ds
        dists[k] = s
    return dists


class ExpertAgent:
    name = "expert"
    privileged = True

    def __init__(self, config: ExpertConfig = ExpertConfig()):
        self.cfg = config
        self.reset()

    def reset(self) -> None:
        self._accel_cmd = 0.0
        self._s_hint: float | None = None
        self.last_safety_brake = False
        self.last_gap_m = float("nan")

    # ------------------------------------------------------------------ the path
    def _path_world(self, p: PrivilegedInfo, with_future: bool) -> tuple[np.ndarray, float]:
        """Lead's driven path from just behind the ego to the lead (plus its future route).

        Returns ``(points (K, 2) world, s_ego)`` where s_ego is the ego's absolute arc length on it.
        """
        dp = p.lead_driven_path
        s_ego, _ = dp.project((p.ego.x_m, p.ego.y_m), hint_s=self._s_hint)
        self._s_hint = s_ego
        pts = dp.points
        s_pts = dp.s_points
        keep = s_pts >= s_ego - self.cfg.path_behind_m
        path = pts[keep]
        if with_future:
            s_future = np.arange(p.lead_route_s + 0.25, p.lead_route_s + self.cfg.future_route_m, 0.25)
            path = np.concatenate([path, p.lead_route.interpolate(s_future)])
        return path, s_ego

    # ------------------------------------------------------------------ control
    def step(self, obs: Observation) -> Command:
        p = obs.privileged
        if p is None:
            raise ValueError("the expert is privileged: the observation must carry PrivilegedInfo")
        ego, lead = p.ego, p.lead
        path, _ = self._path_world(p, with_future=False)
        pred = _predict_pose(ego, self.cfg.delay_s)
        path_ego = inverse_transform_points(pred, path) if len(path) else path
        target = target_on_path(path_ego, lookahead_m(ego.v_mps))
        steer = 0.0 if target is None else pure_pursuit_steer(target, EGO_CAR.wheelbase_m)
        steer = max(-ACTUATOR_LIMITS.steer_max_rad, min(ACTUATOR_LIMITS.steer_max_rad, steer))

        gap = p.lead_driven_path.gap_along_path(ego, lead, EGO_CAR, LEAD_CAR)
        self.last_gap_m = gap
        # decide on the state the command will meet: after the latency and part of the lag
        d = self.cfg.delay_s
        v_pred = max(0.0, ego.v_mps + ego.accel_mps2 * d)
        v_lead_pred = max(0.0, lead.v_mps + lead.accel_mps2 * d)
        gap_pred = gap + (lead.v_mps - ego.v_mps) * d + 0.5 * (lead.accel_mps2 - ego.accel_mps2) * d * d
        a_target, safety = gap_policy_accel(gap_pred, v_pred, v_lead_pred, lead.accel_mps2, FOLLOWING_POLICY,
                                            self.cfg.gains)
        if ego.v_mps < 0.05 and ego.accel_mps2 == 0.0:
            self._accel_cmd = max(self._accel_cmd, 0.0)  # releasing the brake of a standing car is no jerk
        if safety or a_target < self._accel_cmd - 4.0:
            self._accel_cmd = a_target  # safety first: brake at once
        else:
            self._accel_cmd = jerk_limited(self._accel_cmd, a_target, DT_S, self.cfg.gains.comfort_jerk_mps3)
        self.last_safety_brake = safety
        return Command(accel_mps2=self._accel_cmd, steer_rad=steer)

    # ------------------------------------------------------------------ the label
    def plan(self, p: PrivilegedInfo) -> np.ndarray:
        """The planned trajectory: ``(N_WAYPOINTS, 2)`` rear-axle positions (m) in the current ego
        frame, at ``WAYPOINT_DT_S``, 2 * ``WAYPOINT_DT_S``, ... seconds from now."""
        ego, lead = p.ego, p.lead
        path, s_ego = self._path_world(p, with_future=True)
        gap = p.lead_driven_path.gap_along_path(ego, lead, EGO_CAR, LEAD_CAR)
        dists = plan_distances_m(gap, ego.v_mps, self._accel_cmd, lead.v_mps, lead.accel_mps2, self.cfg)
        # place the distances along the path, measured from the ego's projection
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        s_path = np.concatenate([[0.0], np.cumsum(seg)])
        d_ego = np.linalg.norm(path - [ego.x_m, ego.y_m], axis=1)
        s0 = s_path[int(np.argmin(d_ego))]
        q = s0 + np.asarray(dists)
        pts_world = np.stack([np.interp(q, s_path, path[:, 0]), np.interp(q, s_path, path[:, 1])], axis=1)
        return inverse_transform_points(ego.pose, pts_world)


class ExpertPlanFollower:
    """Privileged diagnostic: the expert's planned waypoints driven by the waypoint controller the
    network uses. Its errors are what the controller costs with a perfect plan."""

    name = "expert-plan"
    privileged = True

    def __init__(self):
        from ..control.waypoint_follower import WaypointFollower

        self.expert = ExpertAgent()
        self.follower = WaypointFollower()

    def reset(self) -> None:
        self.expert.reset()

    def step(self, obs: Observation) -> Command:
        self.expert.step(obs)  # keeps the expert's internal state (accel command, hints) current
        plan = self.expert.plan(obs.privileged)
        return self.follower.command(plan, obs.odometry.speed_mps, obs.odometry.yaw_rate_radps)
