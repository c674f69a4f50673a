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


def _projected(path_xy_ego: np.ndarray):
    """The path ``(M, 2)`` as :func:`points_along_path` walks it: its points (joined to the rear axle
    by a straight line when it begins ahead, repeated points dropped), segment vectors and lengths,
    cumulative arc lengths, and the arc length of the rear axle's projection (the nearest point over
    all segments; 0 without segments)."""
    p = np.asarray(path_xy_ego, np.float64).reshape(-1, 2)
    if p[0, 0] > 0.0:  # the path starts ahead: the car must get there first
        p = np.concatenate([np.zeros((1, 2)), p])
    seg_vec = np.diff(p, axis=0)
    seg = np.hypot(seg_vec[:, 0], seg_vec[:, 1])
    keep = seg > 1e-6
    p = np.concatenate([p[:1], p[1:][keep]])
    seg_vec, seg = seg_vec[keep], seg[keep]
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    if len(seg) == 0:
        return p, seg_vec, seg, cum, 0.0
    t = np.clip(-(p[:-1] * seg_vec).sum(1) / seg ** 2, 0.0, 1.0)
    near = p[:-1] + t[:, None] * seg_vec
    k = int(np.argmin(np.hypot(near[:, 0], near[:, 1])))
    return p, seg_vec, seg, cum, float(cum[k] + t[k] * seg[k])


def arc_length_to_end(path_xy_ego: np.ndarray) -> float:
    """Arc length (m) along the path ``(M, 2)``, ordered as for :func:`points_along_path`, from the
    rear axle's projection onto it to its last point (a path that begins ahead is joined to the rear
    axle by a straight line)."""
    _, _, _, cum, s0 = _projected(path_xy_ego)
    return float(cum[-1] - s0)


def points_along_path(path_xy_ego: np.ndarray, distances_m: np.ndarray) -> np.ndarray:
    """Points ``(1 + K, 2)`` on a path at arc lengths ``0, distances_m (K,)`` from the rear axle's
    projection onto it (m, ego frame).

    ``path_xy_ego (M, 2)`` is ordered along the direction of travel (M >= 1). A path that begins
    ahead of the rear axle is joined to it by a straight line; beyond its end the points continue
    in the direction of its last segment (straight ahead for a single point).
    """
    p, seg_vec, seg, cum, s0 = _projected(path_xy_ego)
    if len(seg) == 0:
        return np.stack([p[0] + [d, 0.0] for d in np.concatenate([[0.0], distances_m])])
    s = s0 + np.concatenate([[0.0], np.asarray(distances_m, np.float64)])
    out = np.stack([np.interp(s, cum, p[:, 0]), np.interp(s, cum, p[:, 1])], 1)
    beyond = s > cum[-1]
    if beyond.any():
        u = seg_vec[-1] / seg[-1]
        out[beyond] = p[-1] + (s[beyond] - cum[-1])[:, None] * u
    return out


def smoothed_path(path_xy: np.ndarray, window_m: float) -> np.ndarray:
    """The polyline ``path_xy (M, 2)`` with each inner point replaced by the mean of the points within
    ``window_m / 2`` of it along the path (by arc length; near the ends the window shrinks so that it stays
    symmetric, and the end points stay where they are). A spatial filter: it softens a kink without the lag a
    filter in time would add. ``window_m <= 0`` or fewer than three points: the path unchanged."""
    p = np.asarray(path_xy, np.float64).reshape(-1, 2)
    if window_m <= 0.0 or len(p) < 3:
        return p
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    half = np.minimum(np.minimum(0.5 * window_m, s - s[0]), s[-1] - s)  # (M,) 0 at the ends
    near = np.abs(s[None, :] - s[:, None]) <= half[:, None] + 1e-9  # (M, M) point j within point i's window
    return (near @ p) / near.sum(1, keepdims=True)


def pure_pursuit_steer(target_xy_ego, wheelbase_m: float) -> float:
    """Steering angle (rad, positive left) whose arc from the rear axle passes through the target."""
    x, y = float(target_xy_ego[0]), float(target_xy_ego[1])
    l2 = x * x + y * y
    if l2 < 1e-6:
        return 0.0
    curvature = 2.0 * y / l2
    return math.atan(wheelbase_m * curvature)
