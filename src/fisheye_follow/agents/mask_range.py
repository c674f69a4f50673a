"""Where the lead's mask meets the road: the e2e supervisor's camera-geometry range.

The ray of every cell of the network's image meets the flat road (or a plane a little above it, the
height of a car's lowest visible edge) at some forward distance (:func:`mask_ground_range`); the
nearest such point of the mask's largest blob, ahead of the bumper, is the lead's base
(:func:`mask_ground_gap`). Pure functions of arrays, shared by the agent and the benchmarks.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.mask_blob import largest_blob
from ..protocol import EGO_CAR


def mask_ground_gap(keep: np.ndarray, ground_x: np.ndarray) -> float | None:
    """The geometric gap (m, bumper to the lead's base, forward) of a mask ``keep`` ``(H, W)`` bool,
    given the forward distance at which each of its cells' rays meets the road, ``ground_x``
    (:func:`mask_ground_range`): the nearest such point of the mask's largest blob, ahead of the
    bumper; None when it has none."""
    cell = nearest_ground_cell(keep, ground_x)
    return None if cell is None else float(ground_x[cell]) - EGO_CAR.front_bumper_x_m


def nearest_ground_cell(keep: np.ndarray, ground_x: np.ndarray) -> tuple[int, int] | None:
    """``(row, col)`` of the cell of ``keep``'s largest blob whose ray meets the road nearest ahead of the
    bumper (see :func:`mask_ground_gap`); None when there is none."""
    # a lead's base cannot be behind the ego's own bumper (a far-side cell of the 216-degree lens
    # meets the road behind the car: one such stray cell read as a gap of -24 m and stopped the car)
    hits = np.where(largest_blob(keep) & (ground_x > EGO_CAR.front_bumper_x_m), ground_x, np.inf)
    k = int(np.argmin(hits))  # NaN compares False above, so it is never chosen
    return None if not np.isfinite(hits.flat[k]) else np.unravel_index(k, hits.shape)


def row_step(ground_x: np.ndarray, cell: tuple[int, int]) -> float:
    """Metres of road between ``cell``'s ground hit and that of the cell above it: the step of the
    geometric range when a mask's lowest edge moves up a row (inf at the horizon)."""
    r, c = cell
    step = float(ground_x[r - 1, c] - ground_x[r, c]) if r > 0 else math.inf
    return step if math.isfinite(step) and step > 0 else math.inf


def upsampled_mask(mask_logits: np.ndarray, keep: np.ndarray, size_hw: tuple[int, int],
                   threshold: float) -> np.ndarray:
    """``(H, W)`` bool: the mask logits ``(Hf, Wf)`` bilinearly upsampled to ``size_hw`` (a whole
    multiple) and binarised at the probability ``threshold``, within one cell of the kept cells
    ``keep`` ``(Hf, Wf)`` (which leaves out cells outside the lens)."""
    import cv2
    from scipy import ndimage

    (h, w), (hf, wf) = size_hw, keep.shape
    up = cv2.resize(np.asarray(mask_logits, np.float32), (w, h), interpolation=cv2.INTER_LINEAR)
    near = ndimage.binary_dilation(keep, structure=np.ones((3, 3), bool))
    near = np.repeat(np.repeat(near, h // hf, axis=0), w // wf, axis=1)
    return (up >= np.log(threshold / (1.0 - threshold))) & near


def _cell_rays(cfg, stride: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rays ``(H / stride, W / stride, 3)`` (vehicle frame) of the network image's cells, their
    validity (inside the lens) and the camera's position ``(3,)`` (m, vehicle frame)."""
    from ..camera.default import default_rig

    w, h = cfg.image_size
    rig = default_rig().resized(w, h)
    rays, valid = rig.pixel_grid_rays_vehicle(stride or cfg.feature_stride)
    return np.asarray(rays, np.float64), np.asarray(valid, bool), np.asarray(rig.mount.position_vehicle_m, np.float64)


def mask_ground_range(cfg, clearance_m: float = 0.0, stride: int | None = None) -> np.ndarray | None:
    """``(H / stride, W / stride)`` forward distance (m, ego frame) at which the ray of each cell of
    the network's image (``stride`` pixels; the feature stride by default) meets the plane
    ``clearance_m`` above the road (NaN for rays at or above the horizon, or outside the lens)."""
    rays, valid, cam = _cell_rays(cfg, stride)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = -(cam[2] - clearance_m) / rays[..., 2]
    x = cam[0] + t * rays[..., 0]
    x[~valid | ~(rays[..., 2] < -1e-3)] = np.nan
    return x


def cell_azimuths(cfg) -> tuple[np.ndarray, tuple[float, float]]:
    """The azimuth (rad, ego frame, + left) of each feature cell's ray ``(Hf, Wf)``, NaN outside the
    lens, and the camera's ``(x, y)`` (m, ego frame) the rays leave from."""
    rays, valid, cam = _cell_rays(cfg)
    az = np.arctan2(rays[..., 1], rays[..., 0])
    az[~valid] = np.nan
    return az, (float(cam[0]), float(cam[1]))


def blob_bearing(keep: np.ndarray, azimuth: np.ndarray) -> float | None:
    """The mean azimuth (rad) of the cells of ``keep``'s largest blob (``azimuth`` from
    :func:`cell_azimuths`); None for an empty mask. Against the bearing of the lead's rear axle in the
    roundabout and the U-turn (means over 10-degree bins): within 2 degrees up to 70 degrees off the
    axis, where the network's own lead pose read 10-35 degrees too near the axis beyond 30."""
    a = azimuth[largest_blob(keep)]
    a = a[np.isfinite(a)]
    return float(a.mean()) if len(a) else None


def on_bearing(point_xy, bearing_rad: float, origin_xy) -> tuple[float, float]:
    """``point_xy`` moved onto the ray from ``origin_xy`` at ``bearing_rad``, keeping its distance from
    ``origin_xy`` (m, ego frame)."""
    r = math.hypot(point_xy[0] - origin_xy[0], point_xy[1] - origin_xy[1])
    return origin_xy[0] + r * math.cos(bearing_rad), origin_xy[1] + r * math.sin(bearing_rad)
