"""What a car knows about its own motion: wheel odometry and a yaw-rate gyro, with errors.

``shared/EVALUATION.md`` makes the ego's odometry (wheel speed and yaw rate, with noise and drift)
available to every agent. :class:`Odometry` turns the true motion between two consecutive true
states into the readings such sensors give and integrates them into a pose in an *odometry frame*:
it starts at the pose given to :meth:`Odometry.reset` and drifts away from the truth over time,
while relative motion over a few seconds stays accurate.

Sensor model (all defaults in :class:`OdometryNoise`):

* wheel speed: ``v_meas = (1 + scale_error) * v + noise``; the scale error (tyre radius, ~0.5 %)
  is drawn once per reset; white noise ~0.02 m/s. A standing car reads exactly 0 (no wheel ticks).
* yaw rate: ``w_meas = w + bias + noise``; the bias starts at ~0.002 rad/s (drawn per reset) and
  does a slow random walk; white noise ~0.005 rad/s.

Readings are the *means* over the last period (what tick counts and an integrated gyro give), so
with :attr:`OdometryNoise.none` the odometry pose reproduces the true motion almost exactly.

Also the SE(2) helpers every module uses to go between the world and a car's own frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .path import wrap_angle
from .vehicle_dynamics import VehicleState

Pose = tuple[float, float, float]  # (x_m, y_m, yaw_rad)


# --------------------------------------------------------------------- SE(2)
def compose_pose(a: Pose, b: Pose) -> Pose:
    """``a * b``: the pose ``b`` (given in the frame of ``a``) expressed in the frame ``a`` lives in."""
    ax, ay, ath = a
    c, s = math.cos(ath), math.sin(ath)
    return (ax + c * b[0] - s * b[1], ay + s * b[0] + c * b[1], ath + b[2])


def invert_pose(a: Pose) -> Pose:
    """``a^-1``: the pose of the outer frame's origin in the frame of ``a``."""
    ax, ay, ath = a
    c, s = math.cos(ath), math.sin(ath)
    return (-c * ax - s * ay, s * ax - c * ay, -ath)


def relative_pose(pose_a: Pose, pose_b: Pose) -> Pose:
    """Pose of ``b`` in the frame of ``a`` (``a^-1 * b``), yaw wrapped to [-pi, pi).

    Example: the lead's pose in the ego frame is ``relative_pose(ego_pose, lead_pose)``; the motion
    of a car between two odometry readings is ``relative_pose(pose_then, pose_now)``.
    """
    dx, dy = pose_b[0] - pose_a[0], pose_b[1] - pose_a[1]
    c, s = math.cos(pose_a[2]), math.sin(pose_a[2])
    return (c * dx + s * dy, -s * dx + c * dy, float(wrap_angle(pose_b[2] - pose_a[2])))


def transform_points(pose: Pose, points_local) -> np.ndarray:
    """Points ``(..., 2)`` given in the frame of ``pose`` -> the frame ``pose`` lives in (local to world)."""
    p = np.asarray(points_local, dtype=np.float64)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    x, y = p[..., 0], p[..., 1]
    return np.stack([pose[0] + c * x - s * y, pose[1] + s * x + c * y], axis=-1)


def inverse_transform_points(pose: Pose, points_world) -> np.ndarray:
    """Points ``(..., 2)`` in the outer (world) frame -> the frame of ``pose`` (world to local)."""
    p = np.asarray(points_world, dtype=np.float64)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    dx, dy = p[..., 0] - pose[0], p[..., 1] - pose[1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=-1)


# ------------------------------------------------------------------ sensors
@dataclass(frozen=True)
class OdometryNoise:
    """Error magnitudes (one standard deviation each).

    Attributes:
        speed_scale_std: relative wheel-speed scale error, drawn once per reset (0.005 = 0.5 %).
        speed_noise_mps: white noise on each speed reading (m/s).
        yaw_rate_bias_radps: initial gyro bias, drawn once per reset (rad/s).
        yaw_rate_bias_walk_radps_per_sqrt_s: random-walk density of the bias (rad/s per sqrt(s)).
        yaw_rate_noise_radps: white noise on each yaw-rate reading (rad/s).
    """

    speed_scale_std: float = 0.005
    speed_noise_mps: float = 0.02
    yaw_rate_bias_radps: float = 0.002
    yaw_rate_bias_walk_radps_per_sqrt_s: float = 0.0002
    yaw_rate_noise_radps: float = 0.005

    @staticmethod
    def none() -> "OdometryNoise":
        """Perfect sensors."""
        return OdometryNoise(0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class OdometryReading:
    """One odometry sample.

    Attributes:
        t: time since reset (s).
        speed_mps: measured mean speed over the last period (m/s, >= 0).
        yaw_rate_radps: measured mean yaw rate over the last period (rad/s, counter-clockwise +).
        pose_odom: integrated ``(x_m, y_m, yaw_rad)`` in the odometry frame (yaw continuous).
    """

    t: float
    speed_mps: float
    yaw_rate_radps: float
    pose_odom: Pose


def true_motion(prev: VehicleState, cur: VehicleState) -> tuple[float, float]:
    """Arc length (m) and heading change (rad) between two states a short time apart.

    The path between them is taken as a circular arc (exact for the bicycle model at constant
    steering): arc length = chord * (dyaw / 2) / sin(dyaw / 2).
    """
    dyaw = cur.yaw_rad - prev.yaw_rad
    if abs(dyaw) > math.pi:  # a wrapped yaw: take the short way round
        dyaw = float(wrap_angle(dyaw))
    chord = math.hypot(cur.x_m - prev.x_m, cur.y_m - prev.y_m)
    half = 0.5 * dyaw
    factor = half / math.sin(half) if abs(half) > 1e-9 else 1.0 + half * half / 6.0
    return chord * factor, dyaw


class Odometry:
    """Noisy wheel-speed and yaw-rate sensors integrated into a drifting pose.

    Args:
        seed: seed of the numpy Generator; :meth:`reset` re-seeds, so a reset run replays the
            same errors for the same true motion.
        noise: error magnitudes.
    """

    def __init__(self, seed: int, noise: OdometryNoise = OdometryNoise()):
        self.seed = int(seed)
        self.noise = noise
        self.reset()

    def reset(self, x: float = 0.0, y: float = 0.0, yaw: float = 0.0,
              true_state: VehicleState | None = None) -> None:
        """Start the odometry frame at ``(x, y, yaw)`` and draw new sensor errors.

        ``true_state`` is the car's true state now; it is the reference for the first
        :meth:`update`. Without it the first update only takes its state as the reference: it
        reports the instantaneous speed, a yaw rate of bias plus noise, and does not move the pose.
        """
        self._rng = np.random.default_rng(self.seed)
        n = self.noise
        self.speed_scale = 1.0 + n.speed_scale_std * float(self._rng.standard_normal())
        self.yaw_rate_bias = n.yaw_rate_bias_radps * float(self._rng.standard_normal())
        self._pose: Pose = (float(x), float(y), float(yaw))
        self._prev = true_state
        self._t = 0.0

    @property
    def pose(self) -> Pose:
        """Current odometry-frame pose ``(x_m, y_m, yaw_rad)``."""
        return self._pose

    @property
    def t(self) -> float:
        return self._t

    def update(self, true_state: VehicleState, dt: float) -> OdometryReading:
        """Measure the motion from the previous true state to ``true_state`` over ``dt`` seconds."""
        if dt <= 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        n, rng = self.noise, self._rng
        # draw the same random numbers every call, so the streams stay aligned across runs
        z_speed, z_gyro, z_walk = rng.standard_normal(3)
        self.yaw_rate_bias += n.yaw_rate_bias_walk_radps_per_sqrt_s * math.sqrt(dt) * float(z_walk)
        gyro_error = self.yaw_rate_bias + n.yaw_rate_noise_radps * float(z_gyro)

        if self._prev is None:
            self._prev = true_state
            speed = self._measure_speed(true_state.v_mps, float(z_speed))
            return OdometryReading(self._t, speed, gyro_error, self._pose)

        dist, dyaw = true_motion(self._prev, true_state)
        self._prev = true_state
        self._t += dt
        speed = self._measure_speed(dist / dt, float(z_speed))
        yaw_rate = dyaw / dt + gyro_error
        x, y, yaw = self._pose
        self._pose = _integrate_arc(x, y, yaw, speed * dt, yaw_rate * dt)
        return OdometryReading(self._t, speed, yaw_rate, self._pose)

    def _measure_speed(self, v_true: float, z: float) -> float:
        if v_true <= 1e-6:
            return 0.0  # no wheel ticks: a standing car reads exactly zero
        return max(0.0, self.speed_scale * v_true + self.noise.speed_noise_mps * z)


def _integrate_arc(x: float, y: float, yaw: float, ds: float, dyaw: float) -> Pose:
    half = 0.5 * dyaw
    chord = ds * (math.sin(half) / half if abs(half) > 1e-9 else 1.0 - half * half / 6.0)
    return (x + chord * math.cos(yaw + half), y + chord * math.sin(yaw + half), yaw + dyaw)
