"""The one source of truth for the constants of ``shared/EVALUATION.md``.

Frames: ISO 8855 vehicle frame (x forward, y left, z up), origin at the centre of the rear axle on
the ground. Poses are ``(x_m, y_m, yaw_rad)``.
"""

import math
from dataclasses import dataclass

#: Control and camera period in seconds (20 Hz).
DT_S: float = 0.05

#: Below this speed a car counts as standing (m/s): the e2e supervisor's standstill rules and the
#: late-start perturbation of data generation.
STANDING_MPS: float = 0.3


@dataclass(frozen=True)
class CarSize:
    """Outer dimensions of a car; the reference point is the rear-axle centre on the ground."""

    length_m: float
    width_m: float
    wheelbase_m: float
    rear_overhang_m: float
    height_m: float

    @property
    def front_bumper_x_m(self) -> float:
        """x of the front bumper in the car's own frame."""
        return self.length_m - self.rear_overhang_m

    @property
    def rear_bumper_x_m(self) -> float:
        """x of the rear bumper in the car's own frame (negative: behind the rear axle)."""
        return -self.rear_overhang_m


#: Ego car, like the paper's Changan CS55.
EGO_CAR = CarSize(length_m=4.5, width_m=1.85, wheelbase_m=2.65, rear_overhang_m=0.90, height_m=1.68)
#: Lead car, like the paper's Hechuang Z03.
LEAD_CAR = CarSize(length_m=4.6, width_m=1.9, wheelbase_m=2.75, rear_overhang_m=0.85, height_m=1.56)


def straight_gap_m(lead_x_m: float, lead_y_m: float) -> float:
    """Bumper-to-bumper gap (m) to a lead whose rear axle is at ``(x, y)`` in the ego frame, measured
    on the straight line between the rear axles (the gap along the path when the road is straight)."""
    return math.hypot(lead_x_m, lead_y_m) - LEAD_CAR.rear_overhang_m - EGO_CAR.front_bumper_x_m


@dataclass(frozen=True)
class FollowingPolicy:
    """Desired bumper-to-bumper gap ``d*(v) = standstill_gap_m + time_gap_s * v_ego``."""

    standstill_gap_m: float = 4.0
    time_gap_s: float = 0.5

    def desired_gap_m(self, v_ego_mps):
        return self.standstill_gap_m + self.time_gap_s * v_ego_mps


FOLLOWING_POLICY = FollowingPolicy()


@dataclass(frozen=True)
class ActuatorLimits:
    """Limits and lags of the closed loop (EVALUATION.md, "Realism")."""

    accel_max_mps2: float = 3.0
    accel_min_mps2: float = -7.0
    steer_max_rad: float = 0.61  # about 35 degrees at the road wheels
    steer_rate_max_radps: float = 0.70
    lag_time_constant_s: float = 0.15
    latency_frames: int = 1


ACTUATOR_LIMITS = ActuatorLimits()

#: Number of planned waypoints and their spacing (paper: 10 points over 3 s).
N_WAYPOINTS: int = 10
WAYPOINT_DT_S: float = 0.3
