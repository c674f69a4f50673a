"""Pure-pursuit lateral control on a path given in the ego frame (rear-axle reference point)."""

from __future__ import annotations

import math

import numpy as np


def lookahead_m(v_mps: float, base_m: float = 1.5, gain_s: float = 0.3, max_m: float = 9.0) -> float:
    """Speed-dependent look-ahead distance."""
    return float(min(max_m, base_m + gain_s * max(v_mps, 0.0)))


def target_on_path(path_xy_ego: np.ndarray, distance_m: float) -> np.ndarray | None:
    """The first point of the path at ``distance_m`` from the rear axle, moving forward along it.

    ``path_xy_ego (K, 2)`` is ordered along the direction of travel. Points behind the closest one
    are ignored; if the path ends before the distance is reached, its last point is returned.
    Returns None for an empty path.
    """
    if len(path_xy_ego) == 0:
        return None
    d = np.hypot(path_xy_ego[:, 0], path_xy_ego[:, 1])
    start = int(np.argmin(d))
    ahead = path_xy_ego[start:]
    da = d[start:]
    beyond = np.nonzero(da >= distance_m)[0]
    if len(beyond) == 0:
        return ahead[-1]
    k = int(beyond[0])
    if k == 0:
        return ahead[0]
    # interpolate on the segment that crosses the circle of radius distance_m
    p0, p1 = ahead[k - 1], ahead[k]
    d0, d1 = da[k - 1], da[k]
    w = (distance_m - d0) / max(d1 - d0, 1e-9)
    return p0 + w * (p1 - p0)


def pure_pursuit_steer(target_xy_ego, wheelbase_m: float) -> float:
    """Steering angle (rad, positive left) whose arc from the rear axle passes through the target."""
    x, y = float(target_xy_ego[0]), float(target_xy_ego[1])
    l2 = x * x + y * y
    if l2 < 1e-6:
        return 0.0
    curvature = 2.0 * y / l2
    return math.atan(wheelbase_m * curvature)
