"""Drawing on fisheye frames (all images RGB uint8 ``(H, W, 3)``)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

LEAD_MASK_RGB = (255, 40, 200)
WAYPOINT_RGB = (40, 255, 80)
STEER_PATH_RGB = (255, 220, 40)  # the path the car steers on when it is not the plan's (trail_blend)


def depth_colour(depth_m: np.ndarray, max_m: float = 40.0) -> np.ndarray:
    """Turbo colour map of metric depth (near red, far blue); sky dark blue, outside the lens black."""
    d = np.asarray(depth_m, np.float32)
    finite = np.isfinite(d) & (d > 0)
    v = np.zeros(d.shape, np.uint8)
    # log scale: near metres matter most
    v[finite] = (255 * (1.0 - np.clip(np.log1p(d[finite]) / np.log1p(max_m), 0, 1))).astype(np.uint8)
    out = cv2.applyColorMap(v, cv2.COLORMAP_TURBO)[..., ::-1].copy()
    out[np.isinf(d)] = (10, 10, 40)
    out[d == 0] = 0
    return out


def mask_overlay(rgb: np.ndarray, mask: np.ndarray, colour=LEAD_MASK_RGB, alpha: float = 0.55) -> np.ndarray:
    """``rgb`` with ``mask`` (bool or [0, 1] float, same H x W) tinted in ``colour``."""
    m = np.asarray(mask, np.float32)[..., None] * alpha
    out = rgb.astype(np.float32) * (1 - m) + np.asarray(colour, np.float32) * m
    return np.clip(out, 0, 255).astype(np.uint8)


def draw_waypoints(rgb: np.ndarray, rig, waypoints_ego: np.ndarray, colour=WAYPOINT_RGB, radius: int = 3,
                   height_m: float = 0.0) -> np.ndarray:
    """Waypoints ``(K, 2)`` in the ego frame (rear axle, on the ground) drawn into the image of
    ``rig`` (its camera must have the image's size); invisible points are skipped."""
    out = rgb.copy()
    pts = np.concatenate([np.asarray(waypoints_ego, np.float64), np.full((len(waypoints_ego), 1), height_m)], 1)
    uv, ok = rig.project_vehicle_points(pts)
    prev = None
    for (u, v), good in zip(uv, ok):
        if not good:
            prev = None
            continue
        p = (int(round(u)), int(round(v)))
        if prev is not None:
            cv2.line(out, prev, p, colour, 1, cv2.LINE_AA)
        cv2.circle(out, p, radius, colour, -1, cv2.LINE_AA)
        prev = p
    return out


def label(img: np.ndarray, text: str, scale: float | None = None) -> np.ndarray:
    """Text in the top-left corner, white on a dark band."""
    out = img.copy()
    s = scale if scale is not None else max(0.35, img.shape[1] / 900)
    (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, s, 1)
    cv2.rectangle(out, (0, 0), (tw + 8, th + base + 6), (0, 0, 0), -1)
    cv2.putText(out, text, (4, th + 3), cv2.FONT_HERSHEY_SIMPLEX, s, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def grid(rows: list[list[np.ndarray]], pad: int = 2) -> np.ndarray:
    """Tile equally sized images into rows and columns with a dark padding."""
    h, w = rows[0][0].shape[:2]
    n_cols = max(len(r) for r in rows)
    out = np.full((len(rows) * (h + pad) - pad, n_cols * (w + pad) - pad, 3), 25, np.uint8)
    for i, r in enumerate(rows):
        for j, img in enumerate(r):
            out[i * (h + pad):i * (h + pad) + h, j * (w + pad):j * (w + pad) + w] = img
    return out


def write_png(path, rgb: np.ndarray) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), np.ascontiguousarray(rgb[..., ::-1])):
        raise OSError(f"could not write {path}")
    return path


class VideoWriter:
    """MP4 (mpeg4) video of RGB frames; the size is taken from the first frame."""

    def __init__(self, path, fps: float = 20.0):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fps = fps
        self._w = None

    def write(self, rgb: np.ndarray) -> None:
        if self._w is None:
            h, w = rgb.shape[:2]
            self._w = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*"mp4v"), self.fps, (w, h))
            if not self._w.isOpened():
                raise OSError(f"cannot open a video writer for {self.path}")
        self._w.write(np.ascontiguousarray(rgb[..., ::-1]))

    def close(self) -> None:
        if self._w is not None:
            self._w.release()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
