"""What an agent sees and the interface every agent implements.

Non-privileged agents may read only ``image``, ``t_s`` and ``odometry``. Privileged agents (the
expert, the rule-based baseline's simulated sensors) also get ``privileged``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..sim.lead_driver import DrivenPath
from ..sim.odometry import OdometryReading
from ..sim.path import Polyline
from ..sim.vehicle_dynamics import Command, VehicleState


@dataclass
class PrivilegedInfo:
    """Ground truth only privileged agents may use (world frame)."""

    ego: VehicleState
    lead: VehicleState
    lead_driven_path: DrivenPath  # where the lead's reference point has driven
    lead_route: Polyline  # the lead's planned route (it tracks it within centimetres)
    lead_route_s: float  # the lead's arc length on its route


@dataclass
class Observation:
    """One control step's input. ``image`` is ``(H, W, 3)`` uint8 RGB, or None when not rendered."""

    t_s: float
    image: np.ndarray | None
    odometry: OdometryReading
    privileged: PrivilegedInfo | None = None


class Agent(Protocol):
    name: str
    privileged: bool

    def reset(self) -> None: ...

    def step(self, obs: Observation) -> Command: ...
