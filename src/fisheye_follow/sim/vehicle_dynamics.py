"""Kinematic bicycle model with the actuator realism of ``shared/EVALUATION.md``.

The reference point is the centre of the rear axle (ISO 8855: x forward, y left, z up); the
world frame has x, y on the ground and yaw counter-clockwise from +x. The model is::

    x'   = v cos(yaw)
    y'   = v sin(yaw)
    yaw' = v tan(steer) / wheelbase
    v'   = accel                      (v never below 0: a braking car stops and stays stopped)

between the agent and the car sit, in this order:

1. **Latency**: a FIFO of ``limits.latency_frames`` commands. The command given at step ``k``
   acts from step ``k + latency_frames`` on.
2. **Command limits**: acceleration clipped to ``[accel_min, accel_max]``, steering angle to
   ``+-steer_max``.
3. **First-order lag** (time constant ``limits.lag_time_constant_s``) on acceleration and steering;
   the steering also moves no faster than ``steer_rate_max`` (a rate-limited first-order lag:
   ``steer' = clip((steer_cmd - steer) / tau, -rate, rate)``).

Each control period is integrated in a few sub-steps; within a sub-step the lag and the speed are
integrated exactly and the pose advances along an exact circular arc, so driving at a constant
speed and steering angle traces a circle of radius ``wheelbase / tan(steer)`` to rounding error.
Everything is deterministic.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from ..protocol import ACTUATOR_LIMITS, DT_S, ActuatorLimits, CarSize

#: Sub-steps per control period (a 0.05 s period gives 10 ms sub-steps).
N_SUBSTEPS: int = 5


@dataclass(frozen=True)
class VehicleState:
    """The actual state of a car.

    Attributes:
        x_m, y_m: rear-axle centre in the world frame (m).
        yaw_rad: heading, counter-clockwise from world +x (rad). It is continuous (integrated, not
            wrapped), so after a full roundabout it is near ``2 pi``; wrap it with
            :func:`fisheye_follow.sim.path.wrap_angle` before comparing angles.
        v_mps: forward speed (m/s), never negative.
        accel_mps2: actual longitudinal acceleration (m/s^2): the lagged actuator output, or 0
            while the car stands still with the brakes applied.
        steer_rad: actual road-wheel steering angle (rad), positive to the left.
    """

    x_m: float
    y_m: float
    yaw_rad: float
    v_mps: float = 0.0
    accel_mps2: float = 0.0
    steer_rad: float = 0.0

    @property
    def pose(self) -> tuple[float, float, float]:
        """``(x_m, y_m, yaw_rad)``."""
        return (self.x_m, self.y_m, self.yaw_rad)

    @property
    def xy(self) -> tuple[float, float]:
        return (self.x_m, self.y_m)


@dataclass(frozen=True)
class Command:
    """What an agent asks for: longitudinal acceleration (m/s^2) and road-wheel angle (rad, left +)."""

    accel_mps2: float
    steer_rad: float


def rate_limited_lag(value: float, target: float, tau_s: float, rate_max: float, dt_s: float) -> float:
    """Exact solution after ``dt_s`` of ``x' = clip((target - x) / tau_s, -rate_max, rate_max)``.

    While the error is larger than ``rate_max * tau_s`` the value moves linearly at ``rate_max``;
    after that it decays exponentially toward ``target``.
    """
    err = target - value
    if tau_s <= 0.0:
        step = rate_max * dt_s
        return target if abs(err) <= step else value + math.copysign(step, err)
    knee = rate_max * tau_s  # error below which the lag (not the rate limit) is in charge
    if abs(err) > knee:
        t_linear = (abs(err) - knee) / rate_max
        if dt_s <= t_linear:
            return value + math.copysign(rate_max * dt_s, err)
        value = target - math.copysign(knee, err)
        err = target - value
        dt_s -= t_linear
    return target - err * math.exp(-dt_s / tau_s)


@dataclass
class _Actuated:
    """Internal state: pose, speed and the actuator outputs (the lagged accel may be < 0 at rest)."""

    x: float
    y: float
    yaw: float
    v: float
    accel_actuator: float
    steer: float


class VehicleDynamics:
    """A car driven through latency, limits and lag; see the module docstring.

    Args:
        size: the car (only the wheelbase matters here).
        limits: actuator limits, lag and latency.
        dt: control period (s).
        initial_state: state at construction (default: at the origin, standing still).
    """

    def __init__(self, size: CarSize, limits: ActuatorLimits = ACTUATOR_LIMITS, dt: float = DT_S,
                 initial_state: VehicleState | None = None):
        if dt <= 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        if limits.latency_frames < 0:
            raise ValueError(f"latency_frames must be >= 0, got {limits.latency_frames}")
        self.size = size
        self.limits = limits
        self.dt = float(dt)
        self._queue: deque[Command] = deque()
        self._core = _Actuated(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self._applied = Command(0.0, 0.0)
        self.reset(initial_state or VehicleState(0.0, 0.0, 0.0))

    # ------------------------------------------------------------------ state
    def reset(self, state: VehicleState) -> VehicleState:
        """Put the car in ``state``; the latency FIFO is filled with "keep doing what you do"."""
        if state.v_mps < 0:
            raise ValueError(f"speed must be >= 0, got {state.v_mps}")
        steer = _clip(state.steer_rad, -self.limits.steer_max_rad, self.limits.steer_max_rad)
        self._core = _Actuated(float(state.x_m), float(state.y_m), float(state.yaw_rad), float(state.v_mps),
                               float(state.accel_mps2), steer)
        hold = Command(float(state.accel_mps2), steer)
        self._queue = deque([hold] * self.limits.latency_frames)
        self._applied = hold
        return self.state

    @property
    def state(self) -> VehicleState:
        return self._to_state(self._core)

    @property
    def applied_command(self) -> Command:
        """The command (after clipping) that acted during the last step."""
        return self._applied

    @property
    def pending_commands(self) -> tuple[Command, ...]:
        """Commands given but not yet acting, oldest first (``latency_frames`` of them)."""
        return tuple(self._queue)

    def yaw_rate_radps(self, state: VehicleState | None = None) -> float:
        """Instantaneous yaw rate ``v tan(steer) / wheelbase`` (rad/s) of ``state`` (default: now)."""
        s = state or self.state
        return s.v_mps * math.tan(s.steer_rad) / self.size.wheelbase_m

    # --------------------------------------------------------------- stepping
    def step(self, command: Command) -> VehicleState:
        """Give ``command`` and advance one period; returns the state at the end of the period."""
        self._queue.append(command)
        acting = self._queue.popleft()
        self._applied = self._clip_command(acting)
        self._core = self._advance(self._core, self._applied)
        return self.state

    def predict(self, n_steps: int | None = None, then: Command | None = None) -> VehicleState:
        """State after ``n_steps`` more periods, without changing this object.

        The first steps use the commands already waiting in the latency FIFO; further steps (or all
        of them with zero latency) use ``then`` (default: the last command given). With the default
        ``n_steps = latency_frames`` this is the state at which the next command will start to act.
        """
        n = self.limits.latency_frames if n_steps is None else int(n_steps)
        queued = list(self._queue)
        last = then or (queued[-1] if queued else self._applied)
        core = _Actuated(**vars(self._core))
        for i in range(n):
            core = self._advance(core, self._clip_command(queued[i] if i < len(queued) else last))
        return self._to_state(core)

    # -------------------------------------------------------------- internals
    def _clip_command(self, c: Command) -> Command:
        lim = self.limits
        return Command(_clip(float(c.accel_mps2), lim.accel_min_mps2, lim.accel_max_mps2),
                       _clip(float(c.steer_rad), -lim.steer_max_rad, lim.steer_max_rad))

    def _advance(self, core: _Actuated, cmd: Command) -> _Actuated:
        """Integrate one control period with the (clipped) command held constant."""
        tau = self.limits.lag_time_constant_s
        rate = self.limits.steer_rate_max_radps
        wheelbase = self.size.wheelbase_m
        h = self.dt / N_SUBSTEPS
        decay = math.exp(-h / tau) if tau > 0 else 0.0
        a_cmd, d_cmd = cmd.accel_mps2, cmd.steer_rad
        x, y, yaw, v, a, steer = core.x, core.y, core.yaw, core.v, core.accel_actuator, core.steer
        for _ in range(N_SUBSTEPS):
            # acceleration: exact first-order lag, speed and distance its exact integrals
            a_next = a_cmd + (a - a_cmd) * decay
            if tau > 0:
                dv = a_cmd * h + (a - a_cmd) * tau * (1.0 - decay)
                ds = v * h + 0.5 * a_cmd * h * h + (a - a_cmd) * tau * (h - tau * (1.0 - decay))
            else:
                dv, ds = a_cmd * h, v * h + 0.5 * a_cmd * h * h
            v_next = v + dv
            if v_next <= 0.0:
                # stops within the sub-step (or stays stopped): distance to the stop, speed 0
                ds = 0.5 * v * h * v / (v - v_next) if v > 0.0 else 0.0
                v_next = 0.0
            steer_next = rate_limited_lag(steer, d_cmd, tau, rate, h)
            kappa = math.tan(0.5 * (steer + steer_next)) / wheelbase
            x, y, yaw = _arc(x, y, yaw, ds, kappa * ds)
            v, a, steer = v_next, a_next, steer_next
        return _Actuated(x, y, yaw, v, a, steer)

    @staticmethod
    def _to_state(core: _Actuated) -> VehicleState:
        accel = core.accel_actuator
        if core.v <= 0.0 and accel < 0.0:
            accel = 0.0  # braked at standstill: the car does not move backwards
        return VehicleState(core.x, core.y, core.yaw, core.v, accel, core.steer)


def _arc(x: float, y: float, yaw: float, ds: float, dyaw: float) -> tuple[float, float, float]:
    """Advance a pose by arc length ``ds`` (m) while turning by ``dyaw`` (rad), along a circle."""
    half = 0.5 * dyaw
    chord = ds * (math.sin(half) / half if abs(half) > 1e-9 else 1.0 - half * half / 6.0)
    heading = yaw + half
    return x + chord * math.cos(heading), y + chord * math.sin(heading), yaw + dyaw


def _clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v
