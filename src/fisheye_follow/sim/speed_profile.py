"""The lead's planned speed over time: a sequence of phases, as data.

A phase ramps the speed linearly to ``speed_mps`` with ``|accel| = accel_mps2`` and then holds it;
it lasts ``duration_s`` in all (at least the ramp). Examples::

    {"speed_mps": 5.0, "accel_mps2": 1.0, "duration_s": 30}   # cruise at 5 m/s
    {"speed_mps": 0.0, "accel_mps2": 6.0, "duration_s": 8}    # emergency stop, then stand 8 s
    {"speed_mps": 5.56, "accel_mps2": 2.5, "duration_s": 10}  # sudden acceleration to 20 km/h

Speed is piecewise linear in time, so distance is piecewise quadratic and both are exact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import FisheyeFollowError


@dataclass(frozen=True)
class SpeedPhase:
    speed_mps: float
    accel_mps2: float = 1.0
    duration_s: float = 0.0

    @staticmethod
    def from_dict(d: dict, where: str = "phase") -> "SpeedPhase":
        unknown = set(d) - {"speed_mps", "accel_mps2", "duration_s"}
        if unknown:
            raise FisheyeFollowError(f"{where}: unknown keys {sorted(unknown)}; expected speed_mps, accel_mps2, "
                                     "duration_s")
        try:
            p = SpeedPhase(float(d["speed_mps"]), float(d.get("accel_mps2", 1.0)), float(d.get("duration_s", 0.0)))
        except KeyError:
            raise FisheyeFollowError(f"{where}: 'speed_mps' is required") from None
        except (TypeError, ValueError):
            raise FisheyeFollowError(f"{where}: speed_mps, accel_mps2 and duration_s must be numbers") from None
        if p.speed_mps < 0 or p.accel_mps2 <= 0 or p.duration_s < 0:
            raise FisheyeFollowError(f"{where}: need speed_mps >= 0, accel_mps2 > 0, duration_s >= 0, got {d}")
        return p


class SpeedProfile:
    """Speed ``v(t)`` and distance ``s(t)`` of a phase sequence starting at ``initial_speed_mps``."""

    def __init__(self, phases: list[SpeedPhase], initial_speed_mps: float = 0.0):
        if initial_speed_mps < 0:
            raise FisheyeFollowError("initial_speed_mps must be >= 0")
        # knots of the piecewise linear speed: times and speeds
        t, v = [0.0], [float(initial_speed_mps)]
        for ph in phases:
            ramp = abs(ph.speed_mps - v[-1]) / ph.accel_mps2
            if ramp > 0:
                t.append(t[-1] + ramp)
                v.append(ph.speed_mps)
            hold = max(0.0, ph.duration_s - ramp)
            if hold > 0:
                t.append(t[-1] + hold)
                v.append(ph.speed_mps)
        self.phases = list(phases)
        self.knot_t = np.array(t)
        self.knot_v = np.array(v)
        seg_dist = 0.5 * (self.knot_v[1:] + self.knot_v[:-1]) * np.diff(self.knot_t)
        self.knot_s = np.concatenate([[0.0], np.cumsum(seg_dist)])

    @staticmethod
    def from_dicts(phases: list[dict], initial_speed_mps: float = 0.0, where: str = "speed profile") -> "SpeedProfile":
        return SpeedProfile([SpeedPhase.from_dict(p, f"{where}[{i}]") for i, p in enumerate(phases)],
                            initial_speed_mps)

    @property
    def duration_s(self) -> float:
        return float(self.knot_t[-1])

    def speed_at(self, t):
        """Speed (m/s); after the last phase the final speed holds."""
        return np.interp(t, self.knot_t, self.knot_v)

    def accel_at(self, t):
        """Acceleration (m/s^2) of the segment containing ``t`` (0 outside)."""
        t = np.asarray(t, dtype=np.float64)
        k = np.searchsorted(self.knot_t, t, side="right") - 1
        inside = (k >= 0) & (k < len(self.knot_t) - 1)
        kk = np.clip(k, 0, max(len(self.knot_t) - 2, 0))
        if len(self.knot_t) < 2:
            return np.zeros_like(t)
        slope = np.diff(self.knot_v) / np.diff(self.knot_t)
        return np.where(inside, slope[kk], 0.0)

    def first_stop_s(self, moving_mps: float = 1.0, stopped_mps: float = 0.05) -> float | None:
        """The time (s) the profile first comes to rest after having moved at ``moving_mps`` or more
        (a stop-and-go stop, an emergency stop, the stop before the end); None if it never does."""
        moved = False
        for t, v in zip(self.knot_t, self.knot_v):
            moved = moved or v >= moving_mps
            if moved and v < stopped_mps:
                return float(t)
        return None

    def distance_at(self, t):
        """Distance travelled (m) since t = 0."""
        t = np.asarray(t, dtype=np.float64)
        tc = np.clip(t, 0.0, self.duration_s)
        k = np.clip(np.searchsorted(self.knot_t, tc, side="right") - 1, 0, max(len(self.knot_t) - 2, 0))
        if len(self.knot_t) < 2:
            return self.knot_v[0] * np.maximum(t, 0.0)
        dt = tc - self.knot_t[k]
        v0 = self.knot_v[k]
        a = (self.knot_v[k + 1] - v0) / (self.knot_t[k + 1] - self.knot_t[k])
        s = self.knot_s[k] + v0 * dt + 0.5 * a * dt * dt
        return s + self.knot_v[-1] * np.maximum(t - self.duration_s, 0.0)
