"""Scaramuzza omnidirectional camera model (OCamCalib), vectorised for numpy and torch.

Conventions
-----------
*Pixels* are ``(u, v) = (column, row)``, 0-based, with pixel centres at integer coordinates; the
image covers ``u in [-0.5, W - 0.5]`` and ``v in [-0.5, H - 0.5]``.

*OCamCalib's own frames* are unusual and are kept inside this module:

- its 2D points are ``(row, column)``; the distortion centre ``(xc, yc)`` is therefore
  ``(row, column)`` of the centre;
- its 3D frame ``(X_o, Y_o, Z_o)`` has ``X_o`` along the rows (down), ``Y_o`` along the columns
  (right) and ``Z_o`` along ``pol(0) = a0``: with ``a0 < 0`` (what OCamCalib produces) the optical
  axis, the direction the lens looks into, is ``-Z_o``.

*The camera frame of this project* is the computer-vision one: ``x`` right, ``y`` down, ``z`` forward
along the optical axis (right-handed). So ``x = Y_o``, ``y = X_o``, ``z = -sign(a0) * Z_o``.

*Incidence angle* ``alpha`` is the angle between a ray and the optical axis, in ``[0, pi)``; the lens
sees up to ``max_incidence_rad`` (108 degrees for a 216 degree lens). Pixels beyond it, or outside the
image, are invalid: their rays are NaN and ``valid`` is False. The same holds for points that
project outside the lens's field of view or the image.

Model
-----
``[row - xc, col - yc]^T = A [x', y']^T`` with ``A = [[c, d], [e, 1]]``; ``rho = |(x', y')|``; the ray
in the OCam frame is ``(x', y', pol(rho))``. ``world2cam`` uses OCamCalib's inverse polynomial
``rho = invpol(theta)`` with ``theta = atan(Z_o / sqrt(X_o^2 + Y_o^2))`` (fast) or solves
``pol(rho) * n - Z_o * rho = 0`` by Newton's method from that estimate (exact).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np
import torch

#: Default accuracy of the fitted inverse polynomial, in pixels (max over the valid image).
INVPOL_MAX_ERROR_PX = 1e-3


# ----------------------------------------------------------------------------------------------
# array plumbing: one torch code path serves numpy and torch inputs
# ----------------------------------------------------------------------------------------------
def _to_torch(x) -> tuple[torch.Tensor, callable]:
    """Convert ``x`` to a floating tensor; return it and a function that converts results back."""
    if isinstance(x, torch.Tensor):
        t = x if x.is_floating_point() else x.to(torch.get_default_dtype())
        return t, lambda y: y
    arr = np.asarray(x)
    out_dtype = arr.dtype if arr.dtype in (np.float32, np.float64) else np.float64
    t = torch.from_numpy(np.ascontiguousarray(arr, dtype=np.float64))

    def back(y: torch.Tensor):
        y = y.detach().cpu().numpy()
        return y.astype(out_dtype, copy=False) if y.dtype != np.bool_ else y

    return t, back


def polyval(coeffs_ascending: Sequence[float], x):
    """Evaluate ``sum_i coeffs[i] * x**i`` by Horner's rule (numpy or torch)."""
    result = x * 0.0 + coeffs_ascending[-1]
    for c in reversed(coeffs_ascending[:-1]):
        result = result * x + c
    return result


def _polyval_derivative(coeffs_ascending: Sequence[float], x):
    deriv = [i * c for i, c in enumerate(coeffs_ascending)][1:]
    return polyval(deriv, x) if deriv else x * 0.0


# ----------------------------------------------------------------------------------------------
# the camera
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class OcamCamera:
    """An OCamCalib camera: ``cam2world`` / ``world2cam`` in the project's camera frame.

    Parameters are exactly those of ``calib_results.txt``. ``max_incidence_rad`` is the edge of the
    lens's field of view (half the FOV of the lens circle). If None, it is the largest incidence the
    polynomial maps monotonically inside the image's corners.
    """

    pol: tuple[float, ...]
    invpol: tuple[float, ...]
    xc: float  # OCam row of the distortion centre
    yc: float  # OCam column of the distortion centre
    c: float
    d: float
    e: float
    height: int
    width: int
    max_incidence_rad: float | None = None
    # derived in __post_init__
    rho_max: float = field(init=False, repr=False)
    _zsign: float = field(init=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "pol", tuple(float(p) for p in self.pol))
        object.__setattr__(self, "invpol", tuple(float(p) for p in self.invpol))
        if len(self.pol) < 2 or self.pol[0] == 0.0:
            raise ValueError("pol needs at least two coefficients and a0 != 0")
        if abs(self.c - self.d * self.e) < 1e-12:
            raise ValueError("affine matrix [[c, d], [e, 1]] is singular")
        # forward (the optical axis) is -Z_o when a0 < 0
        object.__setattr__(self, "_zsign", -1.0 if self.pol[0] < 0 else 1.0)
        rho_lim, alpha_lim = _monotonic_limit(self.pol, self._zsign, self._rho_corner())
        if self.max_incidence_rad is None:
            object.__setattr__(self, "max_incidence_rad", float(alpha_lim))
            object.__setattr__(self, "rho_max", float(rho_lim))
        else:
            if not 0.0 < self.max_incidence_rad < math.pi:
                raise ValueError("max_incidence_rad must lie in (0, pi)")
            alpha = min(float(self.max_incidence_rad), alpha_lim)
            object.__setattr__(self, "max_incidence_rad", alpha)
            object.__setattr__(self, "rho_max", float(self.rho_from_incidence(alpha)))

    # ---------------------------------------------------------------- small helpers
    def _rho_corner(self) -> float:
        """Largest ideal radius reached inside the image (at one of its corners)."""
        rows = np.array([-0.5, -0.5, self.height - 0.5, self.height - 0.5]) - self.xc
        cols = np.array([-0.5, self.width - 0.5, -0.5, self.width - 0.5]) - self.yc
        xp, yp = self._unaffine(rows, cols)
        return float(np.max(np.hypot(xp, yp)))

    def _unaffine(self, drow, dcol):
        invdet = 1.0 / (self.c - self.d * self.e)
        xp = invdet * (drow - self.d * dcol)
        yp = invdet * (-self.e * drow + self.c * dcol)
        return xp, yp

    def incidence_from_rho(self, rho):
        """Incidence angle (rad) of the ray at ideal radius ``rho`` (pixels); numpy in, numpy out."""
        rho = np.asarray(rho, dtype=np.float64)
        return np.arctan2(rho, self._zsign * polyval(self.pol, rho))

    def rho_from_incidence(self, alpha_rad: float) -> float:
        """Ideal radius (pixels) at which the polynomial reaches incidence ``alpha_rad`` (bisection)."""
        lo, hi = 0.0, self._rho_corner() * 1.5
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if self.incidence_from_rho(mid) < alpha_rad:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` in pixels."""
        return self.width, self.height

    @property
    def centre_uv(self) -> tuple[float, float]:
        """Distortion centre as ``(u, v) = (column, row)``."""
        return self.yc, self.xc

    # ---------------------------------------------------------------- cam2world
    def cam2world(self, pixels_uv):
        """Unit rays of pixels.

        Args:
            pixels_uv: ``(..., 2)`` pixel coordinates ``(u, v)``; numpy array or torch tensor.
        Returns:
            ``(rays_cam, valid)``: ``(..., 3)`` unit vectors in the camera frame (NaN where invalid)
            and ``(...,)`` booleans, True where the pixel lies in the image and in the lens's FOV.
        """
        px, back = _to_torch(pixels_uv)
        u, v = px[..., 0], px[..., 1]
        xp, yp = self._unaffine(v - self.xc, u - self.yc)
        rho = torch.sqrt(xp * xp + yp * yp + 1e-24)  # the epsilon keeps the gradient finite at the centre
        zp = polyval(self.pol, rho)
        # camera frame: x = Y_o, y = X_o, z = zsign * Z_o
        ray = torch.stack([yp, xp, self._zsign * zp], dim=-1)
        ray = ray / torch.linalg.vector_norm(ray, dim=-1, keepdim=True)
        valid = (
            (u >= -0.5) & (u <= self.width - 0.5) & (v >= -0.5) & (v <= self.height - 0.5)
            & (rho <= self.rho_max)
        )
        ray = torch.where(valid[..., None], ray, torch.full_like(ray, float("nan")))
        return back(ray), back(valid)

    # ---------------------------------------------------------------- world2cam
    def world2cam(self, points_cam, exact: bool = False, newton_iterations: int = 6):
        """Pixels of 3D points (or directions) given in the camera frame.

        Args:
            points_cam: ``(..., 3)`` points in the camera frame (metres or any unit).
            exact: False uses ``invpol`` (fast, accurate to the fit's stated error); True refines
                the radius with Newton's method on ``pol`` to machine precision.
        Returns:
            ``(pixels_uv, valid)``: ``(..., 2)`` pixel coordinates (NaN where invalid) and ``(...,)``
            booleans, True where the point is inside the FOV and lands inside the image.
        """
        pts, back = _to_torch(points_cam)
        xo, yo = pts[..., 1], pts[..., 0]
        zo = self._zsign * pts[..., 2]
        norm_sq = xo * xo + yo * yo
        on_axis = norm_sq <= torch.finfo(pts.dtype).tiny
        # on the axis the direction in the image plane is undefined: use 1 (and 0 below) so that
        # neither value nor gradient is NaN there
        norm_safe = torch.sqrt(torch.where(on_axis, torch.ones_like(norm_sq), norm_sq))
        norm = torch.where(on_axis, torch.zeros_like(norm_safe), norm_safe)
        theta = torch.atan2(zo, norm)
        rho = polyval(self.invpol, theta)
        if exact:
            rho = self._newton_rho(rho, norm, zo, newton_iterations)
        rho = torch.where(on_axis, torch.zeros_like(rho), rho)
        x = xo / norm_safe * rho
        y = yo / norm_safe * rho
        row = x * self.c + y * self.d + self.xc
        col = x * self.e + y + self.yc
        uv = torch.stack([col, row], dim=-1)
        incidence = torch.atan2(norm, pts[..., 2])
        valid = (
            (incidence <= self.max_incidence_rad)
            & ((norm > 0) | (pts[..., 2] > 0))
            & (col >= -0.5) & (col <= self.width - 0.5) & (row >= -0.5) & (row <= self.height - 0.5)
        )
        uv = torch.where(valid[..., None], uv, torch.full_like(uv, float("nan")))
        return back(uv), back(valid)

    def _newton_rho(self, rho, norm, zo, iterations):
        """Solve ``n * pol(rho) - Z_o * rho = 0`` for rho, starting from the invpol estimate."""
        scale = torch.sqrt(norm * norm + zo * zo).clamp_min(torch.finfo(rho.dtype).tiny)
        n, z = norm / scale, zo / scale
        for _ in range(iterations):
            f = n * polyval(self.pol, rho) - z * rho
            df = n * _polyval_derivative(self.pol, rho) - z
            df = torch.where(df.abs() > 1e-12, df, torch.full_like(df, 1e-12))
            rho = rho - f / df
        return rho

    # ---------------------------------------------------------------- derived models
    def resized(self, width: int, height: int) -> "OcamCamera":
        """The exact model of this camera's image resized to ``width x height``.

        Resizing maps pixel centres as ``u' = (u + 0.5) * sx - 0.5`` (OpenCV's ``resize``), with
        ``sx = width / W`` and ``sy = height / H``. The affine matrix absorbs the anisotropy, the
        ideal radius scales by ``sx``, so ``a_i' = a_i * sx**(1 - i)`` and ``invpol' = sx * invpol``.
        """
        sx, sy = width / self.width, height / self.height
        return replace(
            self,
            pol=tuple(a * sx ** (1 - i) for i, a in enumerate(self.pol)),
            invpol=tuple(sx * b for b in self.invpol),
            xc=(self.xc + 0.5) * sy - 0.5,
            yc=(self.yc + 0.5) * sx - 0.5,
            c=self.c * sy / sx,
            d=self.d * sy / sx,
            e=self.e,
            width=int(width),
            height=int(height),
            max_incidence_rad=self.max_incidence_rad,
        )

    def with_fitted_invpol(self, max_error_px: float = INVPOL_MAX_ERROR_PX) -> "OcamCamera":
        """This camera with ``invpol`` refitted from ``pol`` (see :func:`fit_invpol`)."""
        return replace(self, invpol=tuple(fit_invpol(self.pol, self.rho_max, max_error_px)))

    # ---------------------------------------------------------------- field of view
    def fov_deg(self) -> dict[str, float]:
        """Horizontal, vertical and diagonal FOV in degrees, through the distortion centre.

        Horizontal: the angle between the rays of the outermost valid pixel edges left and right of
        the centre on its row (sum of their incidence angles); vertical likewise on its column.
        """
        def span(points_uv: np.ndarray) -> float:
            rays, valid = self.cam2world(points_uv)
            if valid.sum() < 2:
                return 0.0
            inc = np.degrees(np.arccos(np.clip(rays[valid][:, 2], -1.0, 1.0)))
            idx = np.nonzero(valid)[0]
            return float(inc[0] + inc[-1]) if idx.size else 0.0

        n = 8 * max(self.width, self.height) + 1
        us = np.linspace(-0.5, self.width - 0.5, n)
        vs = np.linspace(-0.5, self.height - 0.5, n)
        cu, cv = self.centre_uv
        horiz = span(np.stack([us, np.full_like(us, cv)], -1))
        vert = span(np.stack([np.full_like(vs, cu), vs], -1))
        return {"horizontal": horiz, "vertical": vert, "lens_circle": 2 * math.degrees(self.max_incidence_rad)}


# ----------------------------------------------------------------------------------------------
# fitting
# ----------------------------------------------------------------------------------------------
def _monotonic_limit(pol, zsign, rho_corner, samples=20001):
    """Largest radius (and its incidence) up to which incidence grows with rho, within the image."""
    rho = np.linspace(0.0, rho_corner, samples)
    alpha = np.arctan2(rho, zsign * polyval(pol, rho))
    decreasing = np.nonzero(np.diff(alpha) <= 0)[0]
    k = decreasing[0] if decreasing.size else samples - 1
    return float(rho[k]), float(alpha[k])


def fit_invpol(pol: Sequence[float], rho_max: float, max_error_px: float = INVPOL_MAX_ERROR_PX,
               max_degree: int = 24, samples: int = 4000) -> np.ndarray:
    """Fit OCamCalib's inverse polynomial ``rho = invpol(theta)`` to ``pol``.

    ``theta = atan2(pol(rho), rho)`` is OCamCalib's elevation angle. The fit is least squares over
    ``rho in [0, 1.02 * rho_max]`` of increasing degree until the largest radial error is below
    ``max_error_px``. Raises ValueError if no degree up to ``max_degree`` reaches it.
    """
    pol = [float(p) for p in pol]
    rho = np.linspace(0.0, 1.02 * rho_max, samples)
    theta = np.arctan2(polyval(pol, rho), rho)
    # centre and scale theta for conditioning, then expand back into the raw monomial basis
    t0, ts = 0.5 * (theta.min() + theta.max()), 0.5 * (theta.max() - theta.min())
    best = None
    for degree in range(2, max_degree + 1):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", np.exceptions.RankWarning)
            scaled = np.polynomial.Polynomial.fit(theta, rho, degree, domain=[t0 - ts, t0 + ts])
        coeffs = scaled.convert().coef  # back to the raw variable theta
        err = np.max(np.abs(polyval(list(coeffs), theta) - rho))
        if best is None or err < best[0]:
            best = (err, coeffs)
        if err < max_error_px:
            return coeffs
    raise ValueError(f"invpol fit reached {best[0]:.2e} px, not {max_error_px:.1e} px, "
                     f"with degree <= {max_degree}")
