"""Camera mount (extrinsics) and the rig: camera model + mount, in the vehicle frame.

Vehicle frame: ISO 8855 (x forward, y left, z up), origin at the centre of the rear axle on the
ground. Camera frame: x right, y down, z forward along the optical axis (see :mod:`.ocam`).

A mount with zero angles looks straight ahead along the vehicle's x axis. Its angles rotate the
camera about the vehicle axes in the order roll (about x), pitch (about y), yaw (about z), i.e.
``R_vehicle_from_camera = Rz(yaw) @ Ry(pitch) @ Rx(roll) @ R_BASE``. Following ISO 8855, a positive
pitch tilts the optical axis down towards the ground and a positive yaw turns it to the left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from .ocam import OcamCamera, _to_torch

#: Camera axes (columns: camera x, y, z) expressed in the vehicle frame for a zero mount:
#: camera x (right) = -y_vehicle, camera y (down) = -z_vehicle, camera z (forward) = +x_vehicle.
R_BASE = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def rotation_xyz(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` as a (3, 3) float64 array."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


@dataclass(frozen=True)
class CameraMount:
    """Pose of the camera in the vehicle frame: position (m) and roll/pitch/yaw (rad)."""

    x_m: float
    y_m: float
    z_m: float
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rad: float = 0.0

    @property
    def rotation_vehicle_from_camera(self) -> np.ndarray:
        """(3, 3): columns are the camera axes in the vehicle frame."""
        return rotation_xyz(self.roll_rad, self.pitch_rad, self.yaw_rad) @ R_BASE

    @property
    def position_vehicle_m(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m, self.z_m])

    def perturbed(self, droll_rad: float = 0.0, dpitch_rad: float = 0.0, dyaw_rad: float = 0.0) -> "CameraMount":
        """The same mount with extra angles (camera vibration)."""
        return CameraMount(self.x_m, self.y_m, self.z_m, self.roll_rad + droll_rad,
                           self.pitch_rad + dpitch_rad, self.yaw_rad + dyaw_rad)

    def camera_to_vehicle(self, points_cam):
        """``(..., 3)`` points in the camera frame -> the vehicle frame (numpy or torch)."""
        pts, back = _to_torch(points_cam)
        rot = torch.as_tensor(self.rotation_vehicle_from_camera, dtype=pts.dtype, device=pts.device)
        pos = torch.as_tensor(self.position_vehicle_m, dtype=pts.dtype, device=pts.device)
        return back(pts @ rot.T + pos)

    def vehicle_to_camera(self, points_vehicle):
        """``(..., 3)`` points in the vehicle frame -> the camera frame (numpy or torch)."""
        pts, back = _to_torch(points_vehicle)
        rot = torch.as_tensor(self.rotation_vehicle_from_camera, dtype=pts.dtype, device=pts.device)
        pos = torch.as_tensor(self.position_vehicle_m, dtype=pts.dtype, device=pts.device)
        return back((pts - pos) @ rot)


@dataclass(frozen=True)
class FisheyeRig:
    """One fisheye camera and where it sits on the vehicle."""

    camera: OcamCamera
    mount: CameraMount

    def resized(self, width: int, height: int) -> "FisheyeRig":
        return FisheyeRig(self.camera.resized(width, height), self.mount)

    def pixel_rays_vehicle(self, pixels_uv):
        """``(..., 2)`` pixels -> ``(..., 3)`` unit ray directions in the vehicle frame, and valid."""
        rays_cam, valid = self.camera.cam2world(pixels_uv)
        rays, back = _to_torch(rays_cam)
        rot = torch.as_tensor(self.mount.rotation_vehicle_from_camera, dtype=rays.dtype, device=rays.device)
        return back(rays @ rot.T), valid

    def project_vehicle_points(self, points_vehicle_m, exact: bool = False):
        """``(..., 3)`` points in the vehicle frame (m) -> ``(..., 2)`` pixels and valid."""
        return self.camera.world2cam(self.mount.vehicle_to_camera(points_vehicle_m), exact=exact)

    def pixel_grid_rays_vehicle(self, stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """Rays of the pixel centres ``(H // stride, W // stride, 3)`` and their valid mask.

        With ``stride > 1`` the ray goes through the centre of each ``stride x stride`` cell, the
        point a feature map of that stride samples.
        """
        w, h = self.camera.width // stride, self.camera.height // stride
        u = (np.arange(w) + 0.5) * stride - 0.5
        v = (np.arange(h) + 0.5) * stride - 0.5
        uu, vv = np.meshgrid(u, v)
        return self.pixel_rays_vehicle(np.stack([uu, vv], axis=-1))
