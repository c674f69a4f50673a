"""The metrics of ``shared/EVALUATION.md`` on recorded time series of one episode.

All inputs are per control step (``DT_S`` apart) arrays ``(T,)``. Errors are sampled after a 3 s
warm-up; "avg" is the mean of ``|e|``, "max" the maximum of ``|e|``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..protocol import DT_S

WARMUP_S = 3.0
JERK_LIMIT_MPS3 = 2.5
JERK_SMOOTHING_S = 0.2
TRACKING_GAP_M = 15.0
TRACKING_GAP_MAX_S = 2.0


@dataclass
class EpisodeMetrics:
    avg_long_m: float
    max_long_m: float
    avg_lat_m: float
    max_lat_m: float
    uj_per_km: float
    uj_events: int
    distance_km: float
    pbd_m: float | None  # post-braking distance; None unless both cars ended standing
    collision: str | None
    tracking_kept: bool

    def as_dict(self) -> dict:
        return asdict(self)


def moving_average(x: np.ndarray, window_s: float, dt_s: float = DT_S) -> np.ndarray:
    """Centred moving average over ``window_s`` (edges use the available samples)."""
    n = max(1, int(round(window_s / dt_s)))
    if n == 1:
        return np.asarray(x, np.float64)
    kernel = np.ones(n)
    num = np.convolve(x, kernel, mode="same")
    den = np.convolve(np.ones_like(x, dtype=np.float64), kernel, mode="same")
    return num / den


def uncomfortable_jerk_starts(accel_long: np.ndarray, accel_lat: np.ndarray, dt_s: float = DT_S,
                              limit: float = JERK_LIMIT_MPS3) -> np.ndarray:
    """Step indices ``(E,)`` where a maximal run of steps begins in which the longitudinal or lateral
    jerk, from the 0.2 s moving average of the actual acceleration, exceeds ``limit`` (index i: the
    jerk between steps i and i + 1)."""
    if len(accel_long) < 2:
        return np.zeros(0, np.int64)
    jl = np.diff(moving_average(np.asarray(accel_long, np.float64), JERK_SMOOTHING_S, dt_s)) / dt_s
    jt = np.diff(moving_average(np.asarray(accel_lat, np.float64), JERK_SMOOTHING_S, dt_s)) / dt_s
    over = (np.abs(jl) > limit) | (np.abs(jt) > limit)
    return np.flatnonzero(over & ~np.concatenate([[False], over[:-1]]))


def uncomfortable_jerk_events(accel_long: np.ndarray, accel_lat: np.ndarray, dt_s: float = DT_S,
                              limit: float = JERK_LIMIT_MPS3) -> int:
    """Number of maximal runs of steps in which the longitudinal or lateral jerk, from the
    0.2 s moving average of the actual acceleration, exceeds ``limit``."""
    return int(len(uncomfortable_jerk_starts(accel_long, accel_lat, dt_s, limit)))


def tracking_kept(gap_m: np.ndarray, collision: str | None, dt_s: float = DT_S) -> bool:
    """No collision, and the gap never above 15 m for more than 2 s."""
    if collision is not None:
        return False
    over = np.asarray(gap_m) > TRACKING_GAP_M
    run = longest = 0
    for o in over:
        run = run + 1 if o else 0
        longest = max(longest, run)
    return longest * dt_s <= TRACKING_GAP_MAX_S


def post_braking_distance(gap_m, ego_speed, lead_speed, standing_mps: float = 0.05) -> float | None:
    """Bumper-to-bumper gap once both cars have stopped (the last step where both stand)."""
    both = (np.asarray(ego_speed) < standing_mps) & (np.asarray(lead_speed) < standing_mps)
    if not both[-1]:
        return None
    return float(np.asarray(gap_m)[-1])


def episode_metrics(t_s, e_long_m, e_lat_m, gap_m, ego_speed, ego_accel, ego_yaw_rate, lead_speed,
                    collision: str | None, dt_s: float = DT_S) -> EpisodeMetrics:
    t = np.asarray(t_s)
    w = t >= WARMUP_S
    if not w.any():
        w = np.ones_like(t, bool)
    el, et = np.abs(np.asarray(e_long_m)[w]), np.abs(np.asarray(e_lat_m)[w])
    v = np.asarray(ego_speed, np.float64)
    a_lat = v * np.asarray(ego_yaw_rate, np.float64)
    events = uncomfortable_jerk_events(np.asarray(ego_accel, np.float64), a_lat, dt_s)
    km = float(np.sum(v) * dt_s / 1000.0)
    return EpisodeMetrics(
        avg_long_m=float(el.mean()), max_long_m=float(el.max()), avg_lat_m=float(et.mean()),
        max_lat_m=float(et.max()), uj_per_km=events / km if km > 1e-6 else 0.0, uj_events=events, distance_km=km,
        pbd_m=post_braking_distance(gap_m, ego_speed, lead_speed), collision=collision,
        tracking_kept=tracking_kept(gap_m, collision, dt_s))
