"""Footprints on the ground and overlap tests between them.

A footprint is a convex polygon ``(N, 2)`` in world metres with its vertices in counter-clockwise
order. Cars are oriented rectangles around their rear-axle reference point (ISO 8855: x forward,
y left): from ``-rear_overhang_m`` to ``front_bumper_x_m`` along x and ``+-width_m / 2`` along y.
Overlap uses the separating-axis theorem: two convex polygons are disjoint exactly when some edge
normal of one of them separates their projections. Polygons that only touch (zero penetration,
within ``tol_m``) do not collide.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from ..protocol import CarSize
from .vehicle_dynamics import VehicleState


def car_footprint(x_m: float, y_m: float, yaw_rad: float, size: CarSize, margin: float = 0.0) -> np.ndarray:
    """Corners ``(4, 2)`` of a car whose rear axle is at ``(x_m, y_m)`` heading ``yaw_rad``.

    ``margin`` (m) grows the rectangle on every side (negative shrinks it). Order: rear-right,
    front-right, front-left, rear-left (counter-clockwise).
    """
    back = size.rear_bumper_x_m - margin
    front = size.front_bumper_x_m + margin
    half_w = 0.5 * size.width_m + margin
    return _place([[back, -half_w], [front, -half_w], [front, half_w], [back, half_w]], x_m, y_m, yaw_rad)


def state_footprint(state: VehicleState, size: CarSize, margin: float = 0.0) -> np.ndarray:
    """:func:`car_footprint` of a :class:`VehicleState`."""
    return car_footprint(state.x_m, state.y_m, state.yaw_rad, size, margin)


def box_footprint(cx_m: float, cy_m: float, yaw_rad: float, length_m: float, width_m: float) -> np.ndarray:
    """Corners ``(4, 2)`` of a rectangle centred at ``(cx_m, cy_m)``, its length along ``yaw_rad``."""
    hl, hw = 0.5 * length_m, 0.5 * width_m
    return _place([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]], cx_m, cy_m, yaw_rad)


def circle_footprint(cx_m: float, cy_m: float, radius_m: float, n_sides: int = 12) -> np.ndarray:
    """A regular polygon ``(n_sides, 2)`` circumscribing a circle (a pedestrian, a pole).

    Circumscribed, so it contains the circle: a polygon that misses it misses the circle too.
    """
    r = radius_m / math.cos(math.pi / n_sides)
    a = 2 * math.pi * (np.arange(n_sides) + 0.5) / n_sides
    return np.stack([cx_m + r * np.cos(a), cy_m + r * np.sin(a)], axis=1)


def _place(local, x: float, y: float, yaw: float) -> np.ndarray:
    p = np.asarray(local, dtype=np.float64)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]], axis=1)


def _edge_normals(poly: np.ndarray) -> np.ndarray:
    edges = np.roll(poly, -1, axis=0) - poly
    normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    norm = np.linalg.norm(normals, axis=1, keepdims=True)
    return normals[norm[:, 0] > 1e-12] / norm[norm[:, 0] > 1e-12]


def penetration_depth(a: np.ndarray, b: np.ndarray) -> float:
    """Separating-axis overlap of two convex polygons ``(N, 2)``, ``(M, 2)`` (m).

    Returns the smallest overlap of their projections over all edge normals: positive is how
    deep they interpenetrate (the minimum translation that separates them), zero when they touch,
    negative when they are apart (its magnitude is a lower bound of the distance between them,
    and equals it when the closest features are an edge and a vertex or two parallel edges).
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    axes = np.concatenate([_edge_normals(a), _edge_normals(b)])
    pa, pb = a @ axes.T, b @ axes.T  # projections (N, axes), (M, axes)
    overlap = np.minimum(pa.max(axis=0), pb.max(axis=0)) - np.maximum(pa.min(axis=0), pb.min(axis=0))
    return float(overlap.min())


def polygons_overlap(a: np.ndarray, b: np.ndarray, tol_m: float = 1e-9) -> bool:
    """Whether two convex polygons interpenetrate by more than ``tol_m`` (touching is no overlap)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if not _bounding_circles_meet(a, b, tol_m):
        return False
    return penetration_depth(a, b) > tol_m


def _bounding_circles_meet(a: np.ndarray, b: np.ndarray, tol_m: float) -> bool:
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    ra = np.sqrt(((a - ca) ** 2).sum(axis=1).max())
    rb = np.sqrt(((b - cb) ** 2).sum(axis=1).max())
    return float(np.hypot(*(ca - cb))) <= ra + rb - tol_m


def first_collision(ego_poly: np.ndarray, others: Iterable[tuple[str, np.ndarray]],
                    tol_m: float = 1e-9) -> str | None:
    """Name of the first of ``others`` (in the given order) that ``ego_poly`` overlaps, else None."""
    for name, poly in others:
        if polygons_overlap(ego_poly, poly, tol_m):
            return name
    return None


def all_collisions(ego_poly: np.ndarray, others: Iterable[tuple[str, np.ndarray]],
                   tol_m: float = 1e-9) -> list[str]:
    """Names of all of ``others`` that ``ego_poly`` overlaps, in the given order."""
    return [name for name, poly in others if polygons_overlap(ego_poly, poly, tol_m)]
