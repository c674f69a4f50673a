"""The ground plane as textured raster tiles, generated lazily around the camera.

The world's :class:`~fisheye_follow.sim.scene_types.GroundLayer` (polygons and painted lines) is
rasterised with OpenCV into square tiles of ``tile_m`` metres, at three levels of detail (5, 20 and
80 cm per texel) so that far, grazing ground is sampled from a pre-filtered level instead of aliasing.
Only a window of ``window_tiles x window_tiles`` tiles around the camera is kept: memory is bounded
whatever the route length (about 130 MB at the defaults). Beyond the window the ground is grass.

Tile texel ``[row, col]`` covers world ``x = x0 + (col + 0.5) * res``, ``y = y0 + (row + 0.5) * res``.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import cv2
import numpy as np

from .path import dash_segments
from .scene_types import GroundLayer, Material

#: Albedo (sRGB-ish, 0..1) and texture noise amplitude of each material.
MATERIAL_RGB = {
    Material.GRASS: ((0.24, 0.36, 0.14), 0.22),
    Material.ASPHALT: ((0.27, 0.27, 0.28), 0.10),
    Material.SIDEWALK: ((0.55, 0.53, 0.50), 0.07),
    Material.CURB: ((0.66, 0.65, 0.62), 0.05),
    Material.MARKING_WHITE: ((0.86, 0.86, 0.83), 0.04),
    Material.MARKING_YELLOW: ((0.86, 0.70, 0.16), 0.04),
    Material.DIRT: ((0.42, 0.35, 0.25), 0.15),
    Material.ISLAND: ((0.28, 0.40, 0.16), 0.20),
}
GRASS_RGB = np.array(MATERIAL_RGB[Material.GRASS][0], np.float32)
LEVEL_RES_M = (0.05, 0.20, 0.80)


@dataclass
class GroundWindow:
    """What the renderer's kernel reads: per level an atlas of tiles and the slot grid."""

    atlases: tuple[np.ndarray, ...]  # per level (slots, T_l, T_l, 3) uint8
    slot_grid: np.ndarray  # (G, G) int32 slot of tile (gy, gx) in the window, -1 if none
    origin_xy: tuple[float, float]  # world position of the window's (0, 0) corner
    tile_m: float
    level_res_m: tuple[float, ...]


class GroundRaster:
    """Lazily rasterised, LRU-cached ground tiles of one world (deterministic by ``seed``)."""

    def __init__(self, ground: GroundLayer, seed: int = 0, tile_m: float = 32.0, window_tiles: int = 9,
                 level_res_m: tuple[float, ...] = LEVEL_RES_M):
        self.tile_m = float(tile_m)
        self.window_tiles = int(window_tiles)
        self.level_res_m = tuple(level_res_m)
        self.texels = tuple(int(round(self.tile_m / r)) for r in self.level_res_m)
        self.seed = int(seed)
        self.capacity = self.window_tiles * self.window_tiles + 2 * self.window_tiles
        self.atlases = tuple(np.zeros((self.capacity, t, t, 3), np.uint8) for t in self.texels)
        self._lru: OrderedDict[tuple[int, int], int] = OrderedDict()
        self._free = list(range(self.capacity))[::-1]
        # shapes with their bounding boxes, for quick per-tile selection
        self._polys = [(np.asarray(p, np.float64), Material(m)) for p, m in ground.polygons if len(p) >= 3]
        self._poly_bbox = np.array([[p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max()]
                                    for p, _ in self._polys]).reshape(-1, 4)
        lines = []
        for pts, width, mat, dash in ground.lines:
            pts = np.asarray(pts, np.float64)
            if len(pts) < 2:
                continue
            pieces = [pts] if dash is None else dash_segments(pts, *dash)
            lines += [(q, float(width), Material(mat)) for q in pieces if len(q) >= 2]
        self._lines = lines
        self._line_bbox = np.array([[q[:, 0].min() - w, q[:, 1].min() - w, q[:, 0].max() + w, q[:, 1].max() + w]
                                    for q, w, _ in lines]).reshape(-1, 4)
        self._noise = self._make_noise(self.texels[0])
        self._window_key = None
        self._window: GroundWindow | None = None

    # ------------------------------------------------------------------ textures
    def _make_noise(self, n: int) -> np.ndarray:
        """(n, n) float32 noise, periodic with the tile size so that neighbouring tiles join without a
        seam: fine grain plus a 1/f spectrum of blotches (random phases), about unit standard deviation."""
        rng = np.random.default_rng(self.seed + 7919)
        fy = np.fft.fftfreq(n)[:, None]
        fx = np.fft.rfftfreq(n)[None, :]
        f = np.sqrt(fx * fx + fy * fy) * n  # cycles per tile
        amp = 1.0 / np.maximum(f, 1.0) ** 1.2
        amp[f > n / 12] = 0.0  # only blotches larger than ~12 texels here; the grain is added below
        spec = amp * np.exp(2j * np.pi * rng.random(amp.shape))
        blotch = np.fft.irfft2(spec, s=(n, n))
        blotch /= blotch.std() + 1e-12
        fine = rng.standard_normal((n, n))
        return (0.5 * fine + 0.8 * blotch).astype(np.float32)

    def _rasterise_tile(self, tx: int, ty: int) -> np.ndarray:
        """Level-0 tile (T, T, 3) uint8 for tile index (tx, ty)."""
        n = self.texels[0]
        res = self.level_res_m[0]
        x0, y0 = tx * self.tile_m, ty * self.tile_m
        materials = np.full((n, n), int(Material.GRASS), np.uint8)
        box = np.array([x0, y0, x0 + self.tile_m, y0 + self.tile_m])

        def overlaps(bb):
            return (bb[:, 0] <= box[2]) & (bb[:, 2] >= box[0]) & (bb[:, 1] <= box[3]) & (bb[:, 3] >= box[1])

        shift = 4  # sub-texel precision for OpenCV's fixed-point drawing
        scale = (1 << shift) / res

        def to_px(pts):
            return np.round((pts - [x0, y0]) * scale - 0.5 * (1 << shift)).astype(np.int32)

        for k in np.nonzero(overlaps(self._poly_bbox))[0] if len(self._polys) else []:
            pts, mat = self._polys[k]
            cv2.fillPoly(materials, [to_px(pts)], int(mat), lineType=cv2.LINE_8, shift=shift)
        for k in np.nonzero(overlaps(self._line_bbox))[0] if len(self._lines) else []:
            pts, width, mat = self._lines[k]
            thickness = max(1, int(round(width / res)))
            cv2.polylines(materials, [to_px(pts)], False, int(mat), thickness, lineType=cv2.LINE_8, shift=shift)

        # colour by material, modulated by the tile-periodic noise (continuous across tile borders)
        noise = self._noise
        rgb = np.empty((n, n, 3), np.float32)
        for mat, (colour, amp) in MATERIAL_RGB.items():
            sel = materials == int(mat)
            if not sel.any():
                continue
            f = 1.0 + amp * noise[sel]
            rgb[sel] = np.asarray(colour, np.float32)[None] * f[:, None]
        # paving joints on sidewalks, every 0.6 m in world coordinates
        sel = materials == int(Material.SIDEWALK)
        if sel.any():
            xs = x0 + (np.arange(n) + 0.5) * res
            ys = y0 + (np.arange(n) + 0.5) * res
            joint = ((xs % 0.6) < res)[None, :] | ((ys % 0.6) < res)[:, None]
            rgb[sel & joint] *= 0.8
        return np.clip(rgb * 255.0, 0, 255).astype(np.uint8)

    def _fill_slot(self, slot: int, tx: int, ty: int) -> None:
        tile0 = self._rasterise_tile(tx, ty)
        self.atlases[0][slot] = tile0
        for level in range(1, len(self.texels)):
            t = self.texels[level]
            self.atlases[level][slot] = cv2.resize(tile0, (t, t), interpolation=cv2.INTER_AREA)

    def _slot_for(self, key: tuple[int, int], pinned: set) -> int:
        if key in self._lru:
            self._lru.move_to_end(key)
            return self._lru[key]
        if self._free:
            slot = self._free.pop()
        else:
            victim = next(k for k in self._lru if k not in pinned)
            slot = self._lru.pop(victim)
        self._fill_slot(slot, *key)
        self._lru[key] = slot
        return slot

    # ------------------------------------------------------------------ the window
    def window(self, centre_xy) -> GroundWindow:
        """The tiles around ``centre_xy`` (generated on demand), as the renderer reads them."""
        g = self.window_tiles
        cx = int(math.floor(centre_xy[0] / self.tile_m))
        cy = int(math.floor(centre_xy[1] / self.tile_m))
        key = (cx, cy)
        if key == self._window_key and self._window is not None:
            return self._window
        tx0, ty0 = cx - g // 2, cy - g // 2
        keys = [(tx0 + i, ty0 + j) for j in range(g) for i in range(g)]
        pinned = set(keys)
        grid = np.full((g, g), -1, np.int32)
        for (tx, ty) in keys:
            grid[ty - ty0, tx - tx0] = self._slot_for((tx, ty), pinned)
        self._window_key = key
        self._window = GroundWindow(self.atlases, grid, (tx0 * self.tile_m, ty0 * self.tile_m), self.tile_m,
                                    self.level_res_m)
        return self._window

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in self.atlases)
