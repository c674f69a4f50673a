"""The camera-only end-to-end agent: streaming network -> waypoints -> controller, with a supervisor.

It sees only images, timestamps and odometry. The safety supervisor (beyond the paper, reported
separately so the network's own performance stays visible) brakes when the predicted lead pose
and speed give a time-to-collision or gap below its limits, and slows the car to a stop when the
lead is lost (no mask cells, or the engine reports a fault) for longer than ``lost_after_s``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..control.waypoint_follower import WaypointFollower
from ..protocol import ACTUATOR_LIMITS, EGO_CAR, LEAD_CAR
from ..runtime.engine import EngineOutput, StreamingEngine
from ..sim.vehicle_dynamics import Command
from .base import Observation


@dataclass(frozen=True)
class SupervisorConfig:
    enabled: bool = True
    min_gap_m: float = 2.0
    min_ttc_s: float = 1.5
    lost_after_s: float = 0.5
    lost_decel_mps2: float = 2.5


class E2EAgent:
    privileged = False

    def __init__(self, net, name: str = "e2e", device="cpu", amp_dtype=None,
                 supervisor: SupervisorConfig = SupervisorConfig()):
        self.name = name
        self.engine = StreamingEngine(net, device, amp_dtype)
        self.follower = WaypointFollower()
        self.sup = supervisor
        self.reset()

    def reset(self) -> None:
        self.engine.reset()
        self.last_seen_t: float | None = None
        self.last_cmd = Command(0.0, 0.0)
        self.interventions = {"ttc_or_gap": 0, "lead_lost": 0, "fault": 0}
        self.last_output: EngineOutput | None = None

    def step(self, obs: Observation) -> Command:
        odo = obs.odometry
        out = self.engine.step(obs.image, obs.t_s, odo.pose_odom)
        self.last_output = out
        v = float(odo.speed_mps) if np.isfinite(odo.speed_mps) else 0.0
        yaw_rate = float(odo.yaw_rate_radps) if np.isfinite(odo.yaw_rate_radps) else 0.0
        seen = out.waypoints is not None and out.mask_cells > 0
        if seen:
            self.last_seen_t = obs.t_s
        if out.waypoints is None:
            self.interventions["fault"] += 1
            return self._slow_down(v)
        cmd = self.follower.command(out.waypoints, v, yaw_rate)
        if self.sup.enabled:
            lost_for = obs.t_s - (self.last_seen_t if self.last_seen_t is not None else obs.t_s)
            if not seen and lost_for > self.sup.lost_after_s:
                self.interventions["lead_lost"] += 1
                return self._slow_down(v)
            cmd = self._guard(cmd, out, v)
        self.last_cmd = cmd
        return cmd

    def _slow_down(self, v: float) -> Command:
        a = -self.sup.lost_decel_mps2 if v > 0.05 else -1.0
        self.last_cmd = Command(accel_mps2=a, steer_rad=self.last_cmd.steer_rad)
        return self.last_cmd

    def _guard(self, cmd: Command, out: EngineOutput, v: float) -> Command:
        """Brake if the predicted gap or time-to-collision is below the limits."""
        x, y, _ = out.lead_pose
        gap = float(np.hypot(x, y)) - LEAD_CAR.rear_overhang_m - EGO_CAR.front_bumper_x_m
        closing = v - max(out.lead_speed_mps, 0.0)
        ttc = gap / closing if closing > 0.1 else np.inf
        if gap < self.sup.min_gap_m or ttc < self.sup.min_ttc_s:
            need = -closing * closing / (2 * max(gap - 0.5, 0.1)) if closing > 0 else -1.5
            a = max(ACTUATOR_LIMITS.accel_min_mps2, min(cmd.accel_mps2, need, -1.0))
            if a < cmd.accel_mps2:
                self.interventions["ttc_or_gap"] += 1
                return Command(accel_mps2=a, steer_rad=cmd.steer_rad)
        return cmd


def load_e2e_agent(checkpoint, name: str = "e2e", device="cpu", supervisor: bool = True) -> E2EAgent:
    from ..model.train import autocast_dtype, load_checkpoint

    import torch

    net, ckpt = load_checkpoint(checkpoint, device)
    amp = autocast_dtype("auto", torch.device(device))
    return E2EAgent(net, name=name, device=device, amp_dtype=amp, supervisor=SupervisorConfig(enabled=supervisor))
