"""A picture of the ground plane's 1 m grid seen through a rig, for checking a calibration by eye."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from .mount import FisheyeRig


def valid_pixel_mask(rig: FisheyeRig) -> np.ndarray:
    """``(H, W)`` bool: pixels inside the image and the lens circle."""
    cam = rig.camera
    uu, vv = np.meshgrid(np.arange(cam.width, dtype=np.float64), np.arange(cam.height, dtype=np.float64))
    _, valid = cam.cam2world(np.stack([uu, vv], -1))
    return valid


def draw_ground_grid(rig: FisheyeRig, x_range_m=(-6.0, 40.0), y_range_m=(-20.0, 20.0),
                     spacing_m: float = 1.0, sample_m: float = 0.02) -> np.ndarray:
    """``(H, W, 3)`` uint8 BGR image: the lens area in grey, ground grid lines in the vehicle frame.

    Lines every ``spacing_m``; every fifth line is brighter, the lines x = 0 (rear axle) and y = 0
    (centre line) are coloured. Segments are drawn only where both ends project validly.
    """
    cam = rig.camera
    img = np.zeros((cam.height, cam.width, 3), np.uint8)
    img[valid_pixel_mask(rig)] = (60, 60, 60)

    def draw_line(p0, p1, colour, thickness):
        n = max(2, int(np.linalg.norm(np.subtract(p1, p0)) / sample_m))
        t = np.linspace(0.0, 1.0, n)[:, None]
        pts = np.asarray(p0)[None] * (1 - t) + np.asarray(p1)[None] * t
        uv, ok = rig.project_vehicle_points(np.concatenate([pts, np.zeros((n, 1))], 1))
        both = ok[:-1] & ok[1:]
        segs = np.stack([uv[:-1][both], uv[1:][both]], 1)
        if len(segs):
            cv2.polylines(img, np.round(segs * 4).astype(np.int32), False, colour, thickness, cv2.LINE_AA, shift=2)

    def style(value, axis_colour):
        if abs(value) < 1e-9:
            return axis_colour, 3
        if abs(value / spacing_m) % 5 < 1e-9:
            return (230, 230, 230), 2
        return (150, 150, 150), 1

    for x in np.arange(np.ceil(x_range_m[0] / spacing_m), np.floor(x_range_m[1] / spacing_m) + 1) * spacing_m:
        draw_line((x, y_range_m[0]), (x, y_range_m[1]), *style(x, (60, 60, 255)))
    for y in np.arange(np.ceil(y_range_m[0] / spacing_m), np.floor(y_range_m[1] / spacing_m) + 1) * spacing_m:
        draw_line((x_range_m[0], y), (x_range_m[1], y), *style(y, (60, 220, 60)))
    return img


def write_ground_grid(rig: FisheyeRig, path: str | Path, text_lines: list[str] = ()) -> Path:
    img = draw_ground_grid(rig)
    scale = img.shape[0] / 1080
    for i, line in enumerate(text_lines):
        cv2.putText(img, line, (int(20 * scale), int((40 + 36 * i) * scale)), cv2.FONT_HERSHEY_SIMPLEX,
                    0.9 * scale, (255, 255, 255), max(1, int(2 * scale)), cv2.LINE_AA)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), img)
    return path
