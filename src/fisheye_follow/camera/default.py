"""The project's default sensor: a 216 degree front fisheye like the paper's Senyun IM390.

How the shipped calibration was derived (:func:`derive_default_calibration` reproduces it, and a test
checks the shipped file against it):

1. Lens design. A mildly compressive fisheye, ``r(alpha) = f * (alpha + K3 * alpha**3)`` with the
   incidence ``alpha`` in radians, ``K3 = -0.04`` (the edge of the field is about 14 % denser than an
   equidistant lens), on a 1920x1080 sensor with the distortion centre a little off the image centre
   (row 541.2, column 958.3) and a near-identity affine matrix, as real calibrations report.
2. OCam polynomial. In OCamCalib's frame a pixel at ideal radius ``rho`` sees the ray
   ``(rho, z(rho))`` with ``z = -rho / tan(alpha(rho))``. ``pol = (a0, 0, a2, a3, a4)`` is the least
   squares fit of ``z(rho)`` over the lens circle (OCamCalib's default degree 4 with ``a1 = 0``).
3. Focal length. ``f`` is solved (secant method) so that the fitted model's horizontal field of
   view through the centre, edge to edge of the 1920 pixel row, is 216.0 degrees.
4. Lens circle. The lens images up to 109 degrees of incidence; beyond that (the image corners) the
   sensor is black, as on the real camera.
5. ``invpol`` is fitted from ``pol`` to :data:`~fisheye_follow.camera.ocam.INVPOL_MAX_ERROR_PX`.

Mount (``default_camera.yaml``): at the front of the ego car's bonnet line, 3.55 m ahead of the rear
axle (the front bumper is at 3.60 m), on the centre line, 0.80 m above the ground, pitched 10 degrees
down so that the road from 1 m ahead of the bumper to the horizon is in view.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from ..errors import FisheyeFollowError
from .calib_file import read_calib_results
from .mount import CameraMount, FisheyeRig
from .ocam import OcamCamera

DATA_DIR = Path(str(resources.files("fisheye_follow.camera") / "data"))
DEFAULT_CALIB_PATH = DATA_DIR / "default_calib_results.txt"
DEFAULT_CAMERA_PATH = DATA_DIR / "default_camera.yaml"

SENSOR_WIDTH, SENSOR_HEIGHT = 1920, 1080
#: (width, height) of the frames the simulator renders and the network reads by default: the
#: sensor resized exactly (see OcamCamera.resized); both divisible by 32 for the backbone.
DEFAULT_IMAGE_SIZE = (384, 224)
TARGET_HFOV_DEG = 216.0
LENS_CIRCLE_INCIDENCE_DEG = 109.0
_K3 = -0.04
_CENTRE_ROW, _CENTRE_COL = 541.2, 958.3
_AFFINE = (1.0004, 0.0003, -0.0002)


def _camera_for_focal(f_px: float) -> OcamCamera:
    alpha_max = math.radians(LENS_CIRCLE_INCIDENCE_DEG + 1.0)
    alpha = np.linspace(1e-4, alpha_max, 3000)
    rho = f_px * (alpha + _K3 * alpha**3)
    z = -rho / np.tan(alpha)
    design = np.stack([np.ones_like(rho), rho**2, rho**3, rho**4], axis=1)
    a0, a2, a3, a4 = np.linalg.lstsq(design, z, rcond=None)[0]
    c, d, e = _AFFINE
    cam = OcamCamera(pol=(a0, 0.0, a2, a3, a4), invpol=(1.0,), xc=_CENTRE_ROW, yc=_CENTRE_COL, c=c, d=d, e=e,
                     height=SENSOR_HEIGHT, width=SENSOR_WIDTH,
                     max_incidence_rad=math.radians(LENS_CIRCLE_INCIDENCE_DEG))
    return cam.with_fitted_invpol()


def derive_default_calibration() -> OcamCamera:
    """Rebuild the shipped default calibration from its design (see the module docstring)."""
    def hfov_error(f):
        return _camera_for_focal(f).fov_deg()["horizontal"] - TARGET_HFOV_DEG

    f0, f1 = 580.0, 600.0  # r(108 deg) ~ 960 px
    e0, e1 = hfov_error(f0), hfov_error(f1)
    for _ in range(30):
        if abs(e1) < 1e-4 or e1 == e0:
            break
        f0, f1, e0 = f1, f1 - e1 * (f1 - f0) / (e1 - e0), e1
        e1 = hfov_error(f1)
    return _camera_for_focal(f1)


def load_rig(path: str | Path = DEFAULT_CAMERA_PATH) -> FisheyeRig:
    """Load a camera description (YAML: calibration file, lens circle, mount in degrees/metres)."""
    path = Path(path)
    try:
        spec = yaml.safe_load(path.read_text())
        calib = Path(spec["calibration"])
        if not calib.is_absolute():
            calib = path.parent / calib
        max_inc = spec.get("max_incidence_deg")
        cam = read_calib_results(calib, None if max_inc is None else math.radians(float(max_inc)))
        m = spec["mount"]
        mount = CameraMount(float(m["x_m"]), float(m["y_m"]), float(m["z_m"]), math.radians(float(m["roll_deg"])),
                            math.radians(float(m["pitch_deg"])), math.radians(float(m["yaw_deg"])))
    except FileNotFoundError as exc:
        raise FisheyeFollowError(f"{path}: camera description not found ({exc.filename})") from None
    except (KeyError, TypeError, ValueError, yaml.YAMLError) as exc:
        if isinstance(exc, FisheyeFollowError):
            raise
        raise FisheyeFollowError(f"{path}: expected keys calibration, max_incidence_deg and mount "
                                 f"{{x_m, y_m, z_m, roll_deg, pitch_deg, yaw_deg}} ({exc})") from None
    return FisheyeRig(cam, mount)


def default_rig() -> FisheyeRig:
    """The default camera (1920x1080) on its default mount."""
    return load_rig(DEFAULT_CAMERA_PATH)
