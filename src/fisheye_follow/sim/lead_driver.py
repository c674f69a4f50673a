"""The lead car's driver, and the record of the path it actually drove.

:class:`LeadDriver` drives a route with a planned speed profile through the same actuator model
as the ego (:class:`~fisheye_follow.sim.vehicle_dynamics.VehicleDynamics`: latency, lag, rate and
acceleration limits). It is a privileged controller of its own car: it knows its true state and
the commands still waiting in its latency FIFO, and uses them to predict where the car will be when
a new command starts to act.

* **Path tracking**: the route's curvature as feed-forward (read a little ahead, to make up for the
  steering lag) plus feedback on the lateral and heading error of the rear axle,
  ``kappa = kappa_route - e_lat / L^2 - 2 zeta sin(e_yaw) / L``, where the look-ahead length
  ``L = max(lookahead_min_m, lookahead_time_s * v)`` grows with speed (a critically damped
  approach to the route over a few metres).
* **Speed**: the constant acceleration command that, through the lag, reaches the planned speed
  ``speed_horizon_s`` later (feed-forward on ramps, feedback on errors; see ``_accel``). At a
  planned speed of 0 it holds the brake (no creeping). Near the end of the route it
  brakes (``end_decel_mps2``) so that it stops before the end.

:class:`DrivenPath` is the growing polyline of the positions the lead's reference point actually
drove: the path the following metrics are measured against (``shared/EVALUATION.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..protocol import ACTUATOR_LIMITS, DT_S, EGO_CAR, LEAD_CAR, ActuatorLimits, CarSize
from .path import Polyline, wrap_angle
from .speed_profile import SpeedProfile
from .vehicle_dynamics import Command, VehicleDynamics, VehicleState


@dataclass(frozen=True)
class LeadDriverGains:
    """Tuning of the lead's controller.

    Attributes:
        lookahead_min_m, lookahead_time_s: look-ahead length ``max(min, time * v)`` (m, s) of the
            lateral feedback; shorter is tighter but less damped with the actuator delay.
        damping: damping ratio of the lateral error dynamics.
        speed_horizon_s: the speed controller reaches the planned speed this much later (s);
            shorter is tighter (gain ~ 1 / (T - tau (1 - exp(-T / tau))), ~11 /s at 0.2 s).
        hold_brake_mps2: deceleration held while the plan says "stand still" (m/s^2, > 0).
        end_decel_mps2: deceleration used to stop before the end of the route (m/s^2, > 0).
        end_margin_m: where the reference point stops, before the route's end (m).
        curvature_window_m: half width of the window over which the route's curvature is averaged (m).
        route_step_m: spacing the route is resampled to for tracking (m).
    """

    lookahead_min_m: float = 3.0
    lookahead_time_s: float = 0.8
    damping: float = 1.0
    speed_horizon_s: float = 0.2
    hold_brake_mps2: float = 1.5
    end_decel_mps2: float = 2.0
    end_margin_m: float = 0.5
    curvature_window_m: float = 1.0
    route_step_m: float = 0.25


class _RouteTrack:
    """A route resampled for tracking, with a continuous heading and a smoothed curvature."""

    def __init__(self, route: Polyline, step_m: float, window_m: float):
        if route.length <= 0:
            raise ValueError("the lead's route must have a positive length")
        self.line = route.resampled(min(step_m, route.length / 2))
        xy, s = self.line.xy, self.line.s
        d = np.diff(xy, axis=0)
        self._mid_s = 0.5 * (s[:-1] + s[1:])
        self._heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
        h = window_m
        self._kappa = (self._heading_at(s + h) - self._heading_at(s - h)) / (2 * h)
        self._s = s

    def _heading_at(self, s):
        return np.interp(s, self._mid_s, self._heading)

    def heading_at(self, s: float) -> float:
        """Heading (rad), linearly interpolated between segment headings."""
        return float(np.interp(s, self._mid_s, self._heading))

    def curvature_at(self, s: float) -> float:
        """Curvature (1/m, left +), averaged over the window."""
        return float(np.interp(s, self._s, self._kappa))

    @property
    def length(self) -> float:
        return self.line.length


class LeadDriver:
    """The lead car: drives ``route`` from arc length ``start_s`` with the planned ``speed``.

    Measured tracking (tests): a few mm on straights and ~2 cm in 20 m radius curves at 3-6 m/s;
    speed within ~0.01 m/s on average, worst ~0.25 m/s at the onset of a 6 m/s^2 emergency stop
    (the 0.15 s lag). The route's curvature must stay below what the steering reaches
    (``tan(steer_max) / wheelbase``, a radius of about 4 m); a route with a sharp corner (no arc)
    is cut and overshot, as it would be by a real car.

    Args:
        route: the lead's planned path (world frame, m).
        speed: planned speed over time; ``t = 0`` is the reset.
        start_s: arc length on ``route`` where the rear axle starts (m).
        size: the lead car.
        dt: control period (s).
        limits: actuator model (default: the protocol's, same as the ego's; braking down to
            -7 m/s^2 covers the ~6 m/s^2 emergency stops of the scenarios).
        gains: controller tuning.
    """

    def __init__(self, route: Polyline, speed: SpeedProfile, start_s: float = 0.0, size: CarSize = LEAD_CAR,
                 dt: float = DT_S, limits: ActuatorLimits = ACTUATOR_LIMITS,
                 gains: LeadDriverGains = LeadDriverGains()):
        self.route = route
        self.speed = speed
        self.start_s = float(start_s)
        self.size = size
        self.dt = float(dt)
        self.limits = limits
        self.gains = gains
        self._track = _RouteTrack(route, gains.route_step_m, gains.curvature_window_m)
        if not 0.0 <= self.start_s < self._track.length:
            raise ValueError(f"start_s {start_s} outside the route [0, {self._track.length:.2f})")
        self.dynamics = VehicleDynamics(size, limits, dt)
        self.reset()

    # ---------------------------------------------------------------- public
    def reset(self) -> VehicleState:
        """Back to ``start_s`` at ``t = 0``, on the route, at the planned initial speed."""
        s = self.start_s
        x, y = (float(c) for c in self._track.line.interpolate(s))
        steer = math.atan(self.size.wheelbase_m * self._track.curvature_at(s))
        v0 = float(self.speed.speed_at(0.0))
        a0 = float(self.speed.accel_at(0.0))
        self.dynamics.reset(VehicleState(x, y, self._track.heading_at(s), v0, a0, steer))
        self._t = 0.0
        self._s = s
        self._last_command = Command(a0, steer)
        return self.dynamics.state

    @property
    def t(self) -> float:
        """Time since reset (s)."""
        return self._t

    @property
    def state(self) -> VehicleState:
        return self.dynamics.state

    @property
    def route_s(self) -> float:
        """Arc length of the rear axle's projection on the route (m)."""
        return self._s

    @property
    def last_command(self) -> Command:
        return self._last_command

    def step(self) -> VehicleState:
        """Decide a command, advance one period; returns the new true state."""
        command = self._decide()
        self._last_command = command
        state = self.dynamics.step(command)
        self._t += self.dt
        self._s = self._project(state, self._s)[0]
        return state

    # -------------------------------------------------------------- control
    def _decide(self) -> Command:
        tau = self.limits.lag_time_constant_s
        t_act = self._t + self.limits.latency_frames * self.dt  # when this command starts to act
        pred = self.dynamics.predict()  # the state at t_act
        s_pred, e_lat = self._project(pred, self._s)
        return Command(self._accel(t_act, pred, s_pred, tau), self._steer(pred, s_pred, e_lat, tau))

    def _steer(self, pred: VehicleState, s_pred: float, e_lat: float, tau: float) -> float:
        g = self.gains
        e_yaw = float(wrap_angle(pred.yaw_rad - self._track.heading_at(s_pred)))
        preview = pred.v_mps * (tau + 0.5 * self.dt)  # the steering reaches its target ~tau later
        kappa_ff = self._track.curvature_at(s_pred + preview)
        look = max(g.lookahead_min_m, g.lookahead_time_s * pred.v_mps)
        kappa = kappa_ff - e_lat / look**2 - 2.0 * g.damping * math.sin(e_yaw) / look
        return math.atan(self.size.wheelbase_m * kappa)

    def _accel(self, t_act: float, pred: VehicleState, s_pred: float, tau: float) -> float:
        """The constant command that brings the lagged car to the planned speed ``horizon`` later.

        With a first-order lag, holding ``u`` for ``T`` seconds from speed ``v0`` and acceleration
        ``a0`` gives ``v(T) = v0 + u T + (a0 - u) e`` with ``e = tau (1 - exp(-T / tau))``; solving
        ``v(T) = v_ref(t_act + T)`` for ``u`` gives feed-forward (on a ramp ``u`` is the ramp's
        acceleration) and feedback (a speed error is removed within ~T) in one expression.
        """
        g = self.gains
        horizon = g.speed_horizon_s
        e = tau * (1.0 - math.exp(-horizon / tau)) if tau > 0 else 0.0
        v_ref = float(self.speed.speed_at(t_act + horizon))
        # stop before the end of the route: cap the speed at what a comfortable stop allows
        to_go = self._track.length - g.end_margin_m - (s_pred + pred.v_mps * horizon)
        v_ref = min(v_ref, math.sqrt(2.0 * g.end_decel_mps2 * to_go) if to_go > 0 else 0.0)
        accel = (v_ref - pred.v_mps - pred.accel_mps2 * e) / (horizon - e)
        if v_ref < 0.05 and pred.v_mps < 0.3:
            accel = min(accel, -g.hold_brake_mps2)  # plan says stand: hold the brake, do not creep
        return accel

    def _project(self, state: VehicleState, s_hint: float) -> tuple[float, float]:
        reach = state.v_mps * self.dt * (self.limits.latency_frames + 1)
        s, lat = self._track.line.project(np.array([state.x_m, state.y_m]), s_hint - 2.0, s_hint + reach + 5.0)
        return float(s), float(lat)


class DrivenPath:
    """The positions the lead's reference point actually drove, as a growing polyline.

    Arc lengths are absolute: measured from the first point ever recorded, so they stay valid when
    old points are dropped (only the last ``max_length_m`` are kept, so a long drive uses bounded
    memory). Appending is amortised O(1); :meth:`project` searches a window around a hint.

    Args:
        max_length_m: how much of the driven path to keep (m).
        min_spacing_m: a new point closer than this to the last one is not stored (m).
        initial_points: optional ``(K, 2)`` path to start with (e.g. the route behind the lead's
            start, so a follower behind it projects onto something meaningful).
    """

    def __init__(self, max_length_m: float = 300.0, min_spacing_m: float = 0.05, initial_points=None):
        if max_length_m <= 0 or min_spacing_m <= 0:
            raise ValueError("max_length_m and min_spacing_m must be > 0")
        self.max_length_m = float(max_length_m)
        self.min_spacing_m = float(min_spacing_m)
        self._capacity = 2 * int(math.ceil(self.max_length_m / self.min_spacing_m)) + 16
        self._xy = np.empty((self._capacity, 2))
        self._s = np.empty(self._capacity)
        self._start = 0  # index of the oldest kept point
        self._n = 0  # one past the newest
        self._bumper_hint: float | None = None
        if initial_points is not None:
            for p in np.asarray(initial_points, dtype=np.float64).reshape(-1, 2):
                self.append(p)

    # -------------------------------------------------------------- growing
    def append(self, xy) -> bool:
        """Record a position (m); returns False when it was within ``min_spacing_m`` of the last."""
        x, y = float(xy[0]), float(xy[1])
        if self._n > self._start:
            lx, ly = self._xy[self._n - 1]
            step = math.hypot(x - lx, y - ly)
            if step < self.min_spacing_m:
                return False
            s = self._s[self._n - 1] + step
        else:
            s = 0.0
        if self._n == self._capacity:
            self._compact()
        self._xy[self._n] = (x, y)
        self._s[self._n] = s
        self._n += 1
        self._drop_old()
        return True

    def append_state(self, state: VehicleState) -> bool:
        """Record the reference point of ``state``."""
        return self.append((state.x_m, state.y_m))

    def _drop_old(self) -> None:
        oldest_kept = self._s[self._n - 1] - self.max_length_m
        # keep one point at or before the cut so the kept part covers the full max_length_m
        while self._start + 1 < self._n and self._s[self._start + 1] <= oldest_kept:
            self._start += 1

    def _compact(self) -> None:
        n = self._n - self._start
        self._xy[:n] = self._xy[self._start:self._n]
        self._s[:n] = self._s[self._start:self._n]
        self._start, self._n = 0, n

    # --------------------------------------------------------------- views
    def __len__(self) -> int:
        return self._n - self._start

    @property
    def points(self) -> np.ndarray:
        """The kept points ``(K, 2)`` (a read-only view)."""
        v = self._xy[self._start:self._n]
        v.flags.writeable = False
        return v

    @property
    def s_points(self) -> np.ndarray:
        """Absolute arc length of each kept point ``(K,)`` (a read-only view)."""
        v = self._s[self._start:self._n]
        v.flags.writeable = False
        return v

    @property
    def s_start_m(self) -> float:
        """Absolute arc length of the oldest kept point."""
        return float(self._s[self._start]) if len(self) else 0.0

    @property
    def s_end_m(self) -> float:
        """Absolute arc length of the newest point (the total length driven)."""
        return float(self._s[self._n - 1]) if len(self) else 0.0

    def polyline(self) -> Polyline:
        """The kept part as a :class:`Polyline` (a copy). Its own ``s`` starts at 0: add
        :attr:`s_start_m` to get the absolute arc lengths used by :meth:`project`."""
        self._require_points()
        return Polyline.from_points(self._xy[self._start:self._n].copy())

    def interpolate(self, s_abs) -> np.ndarray:
        """Points ``(..., 2)`` at absolute arc lengths (clamped to the kept part)."""
        self._require_points()
        s = self._s[self._start:self._n]
        xy = self._xy[self._start:self._n]
        return np.stack([np.interp(s_abs, s, xy[:, 0]), np.interp(s_abs, s, xy[:, 1])], axis=-1)

    def heading_at(self, s_abs: float) -> float:
        """Heading (rad) of the segment at absolute arc length ``s_abs``."""
        return float(self._view().heading_at(s_abs))

    # ---------------------------------------------------------- projection
    def project(self, point, hint_s: float | None = None, back_m: float = 5.0,
                ahead_m: float = 10.0) -> tuple[float, float]:
        """Closest point of the driven path to ``point`` (m).

        Args:
            point: ``(x, y)`` in the world frame.
            hint_s: absolute arc length near which to search (e.g. the last answer for the same
                follower); the window is ``[hint_s - back_m, hint_s + ahead_m]``. ``None`` searches
                everything (O(K)). If the answer lies on the window's edge the window is widened.
        Returns:
            ``(s_abs, lateral_m)``: absolute arc length of the closest point and the signed distance,
            left of the direction of travel positive. Before the first or after the last point the
            end segment is extended (``s`` below :attr:`s_start_m` or beyond :attr:`s_end_m`).
        """
        view = self._view()
        p = np.asarray(point, dtype=np.float64)[:2]
        if len(self) == 1:
            return self.s_start_m, float(np.hypot(*(p - view.xy[0])))
        if hint_s is None:
            s, lat = view.project(p)
            return float(s), float(lat)
        s_arr, last = view.s, len(view.s) - 1
        for _ in range(4):
            s, lat = view.project(p, hint_s - back_m, hint_s + ahead_m)
            s = float(s)
            # the window Polyline.project searched, in vertex indices (the same rounding it uses)
            i_lo = max(0, int(np.searchsorted(s_arr, hint_s - back_m, side="right")) - 1)
            i_hi = min(last, int(np.searchsorted(s_arr, hint_s + ahead_m)) + 1)
            on_edge = (i_lo > 0 and s <= s_arr[i_lo] + 1e-9) or (i_hi < last and s >= s_arr[i_hi] - 1e-9)
            if not on_edge:
                break
            back_m, ahead_m = 4 * back_m, 4 * ahead_m  # the closest point may lie outside: widen
        return s, float(lat)

    def gap_along_path(self, ego_state: VehicleState, lead_state: VehicleState, ego_size: CarSize = EGO_CAR,
                       lead_size: CarSize = LEAD_CAR, hint_s: float | None = None) -> float:
        """Bumper-to-bumper gap (m) along the driven path, as ``shared/EVALUATION.md`` defines it.

        The ego's front bumper point (``front_bumper_x_m`` ahead of its rear axle, along its heading)
        is projected onto the driven path; the lead's rear bumper lies ``rear_overhang_m`` behind the
        projection of the lead's reference point. Negative when the bumpers overlap along the path.
        The bumper's last projection is remembered as the next hint when ``hint_s`` is None.
        """
        fb = ego_size.front_bumper_x_m
        bumper = (ego_state.x_m + fb * math.cos(ego_state.yaw_rad), ego_state.y_m + fb * math.sin(ego_state.yaw_rad))
        s_bumper, _ = self.project(bumper, hint_s if hint_s is not None else self._bumper_hint)
        self._bumper_hint = s_bumper
        s_lead, _ = self.project((lead_state.x_m, lead_state.y_m), self.s_end_m, back_m=5.0, ahead_m=5.0)
        return (s_lead - lead_size.rear_overhang_m) - s_bumper

    # ------------------------------------------------------------ internals
    def _view(self) -> Polyline:
        """A zero-copy Polyline over the kept points with absolute ``s`` (for internal queries)."""
        self._require_points()
        return Polyline(self._xy[self._start:self._n], self._s[self._start:self._n])

    def _require_points(self) -> None:
        if not len(self):
            raise ValueError("the driven path has no points yet")
