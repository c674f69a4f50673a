"""What the lens and the sensor do to a rendered image: rain drops, exposure, vignetting, noise.

Camera vibration is not here: it moves the camera, so the renderer applies it (``jitter_rad``).
All effects are seeded and stateful across frames (drops slide and persist, exposure drifts), so
one :class:`LensEffects` object belongs to one episode.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class SensorConditions:
    """Per-episode settings of the image degradations."""

    rain: float = 0.0  # 0 none .. 1 heavy: number of drops on the lens and blur
    noise_sigma: float = 2.0  # read noise, in 8-bit grey levels
    exposure_jitter: float = 0.05  # relative std of the slowly drifting exposure gain
    vibration_deg: float = 0.3  # std of the pitch and roll jitter of the camera
    gain: float = 1.0  # analogue gain (night: > 1, which also raises the noise)


@dataclass
class _Drop:
    u: float
    v: float
    r: float
    speed: float  # pixels per frame, sliding down


class LensEffects:
    """Apply the sensor pipeline to frames of one episode (``apply(rgb) -> rgb``)."""

    def __init__(self, width: int, height: int, valid: np.ndarray, cond: SensorConditions, seed: int):
        self.w, self.h = width, height
        self.valid = valid
        self.cond = cond
        self.rng = np.random.default_rng(seed)
        self.exposure = 1.0
        n_drops = int(round(cond.rain * 14))
        self.drops = [self._new_drop(anywhere=True) for _ in range(n_drops)]
        # fisheye vignetting: fall-off with distance from the centre
        yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
        r = np.hypot((xx - width / 2) / (width / 2), (yy - height / 2) / (width / 2))
        self.vignette = (1.0 - 0.25 * r**2).clip(0.55, 1.0)[..., None].astype(np.float32)

    def _new_drop(self, anywhere: bool) -> _Drop:
        scale = self.w / 384.0
        return _Drop(u=float(self.rng.uniform(0, self.w)),
                     v=float(self.rng.uniform(0, self.h) if anywhere else self.rng.uniform(-0.1 * self.h, 0)),
                     r=float(self.rng.uniform(4, 13) * scale), speed=float(self.rng.uniform(0.0, 0.6) * scale))

    def camera_jitter(self) -> tuple[float, float, float]:
        """(roll, pitch, yaw) jitter in radians for this frame's camera pose."""
        s = np.radians(self.cond.vibration_deg)
        roll, pitch = self.rng.normal(0.0, s, size=2)
        return float(roll), float(pitch), 0.0

    def apply(self, rgb: np.ndarray) -> np.ndarray:
        """Degrade one ``(H, W, 3)`` uint8 frame; returns a new uint8 frame."""
        img = rgb.astype(np.float32)
        c = self.cond
        if c.rain > 0:
            img = cv2.GaussianBlur(img, (0, 0), 0.4 + 0.8 * c.rain)
            img = self._drops(img)
        # exposure: a slow random walk around 1, plus the analogue gain
        self.exposure = float(np.clip(self.exposure + self.rng.normal(0.0, 0.25 * c.exposure_jitter)
                                      - 0.05 * (self.exposure - 1.0), 1.0 - 3 * c.exposure_jitter,
                                      1.0 + 3 * c.exposure_jitter))
        img *= self.exposure * c.gain * self.vignette
        sigma = c.noise_sigma * np.sqrt(c.gain)
        if sigma > 0:
            shot = np.sqrt(np.maximum(img, 0.0) / 255.0) * 3.0 * np.sqrt(c.gain)
            img += self.rng.standard_normal(img.shape, dtype=np.float32) * (sigma + shot)
        img[~self.valid] = 0.0
        return np.clip(img + 0.5, 0, 255).astype(np.uint8)

    def _drops(self, img: np.ndarray) -> np.ndarray:
        """Water drops: each shows a blurred, inverted, magnified view of what lies around it."""
        blurred = cv2.GaussianBlur(img, (0, 0), 3.0)
        out = img
        for i, d in enumerate(self.drops):
            d.v += d.speed
            if d.v - d.r > self.h:
                self.drops[i] = d = self._new_drop(anywhere=False)
            r = int(np.ceil(d.r))
            u0, v0 = int(d.u) - r, int(d.v) - r
            u1, v1 = u0 + 2 * r + 1, v0 + 2 * r + 1
            if u1 <= 0 or v1 <= 0 or u0 >= self.w or v0 >= self.h:
                continue
            yy, xx = np.mgrid[v0:v1, u0:u1].astype(np.float32)
            dx, dy = (xx - d.u) / d.r, (yy - d.v) / d.r
            inside = dx * dx + dy * dy <= 1.0
            # refraction: sample the blurred image at the point mirrored through the drop centre,
            # spread over twice the drop's radius (a drop is a small, strong lens)
            su = np.clip(d.u - 2.0 * dx * d.r, 0, self.w - 1).astype(np.int32)
            sv = np.clip(d.v - 2.0 * dy * d.r, 0, self.h - 1).astype(np.int32)
            ys, xs = np.clip(yy, 0, self.h - 1).astype(np.int32), np.clip(xx, 0, self.w - 1).astype(np.int32)
            ok = inside & (xx >= 0) & (xx < self.w) & (yy >= 0) & (yy < self.h)
            rim = np.clip((dx * dx + dy * dy - 0.7) / 0.3, 0, 1)[..., None]
            val = blurred[sv, su] * (1.0 - 0.35 * rim) + 12.0
            out[ys[ok], xs[ok]] = val[ok]
        return out
