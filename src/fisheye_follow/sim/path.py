"""Polylines in the ground plane: arc length, interpolation, headings and signed projections."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def wrap_angle(a):
    """Wrap angles (rad) to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True)
class Polyline:
    """A 2D path ``xy (K, 2)`` in metres with cumulative arc length ``s (K,)``.

    Consecutive duplicate points are removed on construction. Queries beyond the ends clamp
    (interpolate, heading) or extrapolate along the end segments (project).
    """

    xy: np.ndarray
    s: np.ndarray

    @staticmethod
    def from_points(points_xy) -> "Polyline":
        pts = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
        if len(pts) == 0:
            raise ValueError("a polyline needs at least one point")
        keep = np.ones(len(pts), bool)
        keep[1:] = np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9
        pts = pts[keep]
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        return Polyline(pts, s)

    @property
    def length(self) -> float:
        return float(self.s[-1])

    def interpolate(self, s_query):
        """Points ``(..., 2)`` at arc lengths ``s_query`` (clamped to [0, length])."""
        sq = np.clip(np.asarray(s_query, dtype=np.float64), 0.0, self.length)
        if len(self.xy) == 1:
            return np.broadcast_to(self.xy[0], sq.shape + (2,)).copy()
        x = np.interp(sq, self.s, self.xy[:, 0])
        y = np.interp(sq, self.s, self.xy[:, 1])
        return np.stack([x, y], axis=-1)

    def heading_at(self, s_query):
        """Heading (rad) of the segment at arc length ``s_query``."""
        if len(self.xy) < 2:
            return np.zeros(np.shape(s_query))
        seg = np.clip(np.searchsorted(self.s, np.asarray(s_query, dtype=np.float64), side="right") - 1,
                      0, len(self.xy) - 2)
        d = self.xy[seg + 1] - self.xy[seg]
        return np.arctan2(d[..., 1], d[..., 0])

    def project(self, points_xy, s_min: float | None = None, s_max: float | None = None):
        """Closest point on the polyline for each query point.

        Args:
            points_xy: ``(..., 2)``.
            s_min, s_max: optionally restrict the search to this arc-length window (for tracking
                a position along a long path without jumping to another part that passes close by).
        Returns:
            ``(s, lateral)``: arc length of the closest point and the signed distance to it,
            positive to the left of the direction of travel. Beyond the first or last point the
            end segment is extended, so ``s`` may be negative or exceed ``length``.
        """
        pts = np.asarray(points_xy, dtype=np.float64)
        shape = pts.shape[:-1]
        pts = pts.reshape(-1, 2)
        if len(self.xy) < 2:
            d = pts - self.xy[0]
            return np.zeros(shape), np.linalg.norm(d, axis=-1).reshape(shape)
        lo = 0 if s_min is None else max(0, int(np.searchsorted(self.s, s_min, side="right")) - 1)
        hi = len(self.xy) - 1 if s_max is None else min(len(self.xy) - 1, int(np.searchsorted(self.s, s_max)) + 1)
        lo = min(lo, len(self.xy) - 2)  # a window starting beyond the last point: search the end segment
        hi = max(hi, lo + 1)
        a = self.xy[lo:hi]  # segment starts (S, 2)
        b = self.xy[lo + 1:hi + 1]
        ab = b - a
        seg_len = np.linalg.norm(ab, axis=1)
        t = np.einsum("nsk,sk->ns", pts[:, None, :] - a[None], ab) / (seg_len**2)[None]
        first, last = (lo == 0), (hi == len(self.xy) - 1)
        t_lo = np.full(len(a), 0.0)
        t_hi = np.full(len(a), 1.0)
        if first:
            t_lo[0] = -np.inf
        if last:
            t_hi[-1] = np.inf
        tc = np.clip(t, t_lo[None], t_hi[None])
        closest = a[None] + tc[..., None] * ab[None]
        dist = np.linalg.norm(pts[:, None, :] - closest, axis=-1)
        k = np.argmin(dist, axis=1)
        rows = np.arange(len(pts))
        s = self.s[lo + k] + tc[rows, k] * seg_len[k]
        rel = pts - a[k]
        cross = ab[k, 0] * rel[:, 1] - ab[k, 1] * rel[:, 0]
        lateral = np.sign(cross) * dist[rows, k]
        return s.reshape(shape), lateral.reshape(shape)

    def resampled(self, step_m: float) -> "Polyline":
        """The same path sampled every ``step_m`` metres (ends kept)."""
        n = max(2, int(np.ceil(self.length / step_m)) + 1)
        return Polyline.from_points(self.interpolate(np.linspace(0.0, self.length, n)))

    def offset(self, lateral_m: float) -> np.ndarray:
        """Points ``(K, 2)`` shifted by ``lateral_m`` to the left (negative: right), per-vertex normals."""
        if len(self.xy) < 2:
            return self.xy.copy()
        d = np.gradient(self.xy, axis=0)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        normal = np.stack([-d[:, 1], d[:, 0]], axis=1)
        return self.xy + lateral_m * normal


def dash_segments(points_xy: np.ndarray, on_m: float, off_m: float) -> list[np.ndarray]:
    """Split a polyline ``(P, 2)`` into its painted dashes: ``on_m`` painted, ``off_m`` gap, repeated."""
    pts = np.asarray(points_xy, dtype=np.float64)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    out, start = [], 0.0
    while start < s[-1]:
        end = min(start + on_m, s[-1])
        ts = np.concatenate([[start], s[(s > start) & (s < end)], [end]])
        out.append(np.stack([np.interp(ts, s, pts[:, 0]), np.interp(ts, s, pts[:, 1])], 1))
        start += on_m + off_m
    return out
