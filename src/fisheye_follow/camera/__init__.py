"""Fisheye camera: the OCamCalib model, its file format, the mount, and the default sensor."""

from .calib_file import format_calib_results, read_calib_results, write_calib_results
from .default import DEFAULT_CALIB_PATH, DEFAULT_CAMERA_PATH, default_rig, derive_default_calibration, load_rig
from .mount import CameraMount, FisheyeRig, rotation_xyz
from .ocam import INVPOL_MAX_ERROR_PX, OcamCamera, fit_invpol

__all__ = [
    "OcamCamera", "fit_invpol", "INVPOL_MAX_ERROR_PX", "read_calib_results", "write_calib_results",
    "format_calib_results", "CameraMount", "FisheyeRig", "rotation_xyz", "default_rig", "load_rig",
    "derive_default_calibration", "DEFAULT_CALIB_PATH", "DEFAULT_CAMERA_PATH",
]
