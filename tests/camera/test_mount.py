import math

import numpy as np
import torch

from fisheye_follow.camera import CameraMount, rotation_xyz


def test_zero_mount_looks_forward_along_vehicle_x():
    m = CameraMount(1.0, 0.0, 1.0)
    r = m.rotation_vehicle_from_camera
    np.testing.assert_allclose(r @ [0, 0, 1], [1, 0, 0])  # optical axis -> forward
    np.testing.assert_allclose(r @ [1, 0, 0], [0, -1, 0])  # image right -> vehicle right (-y)
    np.testing.assert_allclose(r @ [0, 1, 0], [0, 0, -1])  # image down -> vehicle down
    assert abs(np.linalg.det(r) - 1) < 1e-12


def test_positive_pitch_looks_down_and_positive_yaw_looks_left():
    down = CameraMount(0, 0, 1, pitch_rad=math.radians(10)).rotation_vehicle_from_camera @ [0, 0, 1]
    assert down[2] < 0 and abs(math.degrees(math.asin(-down[2])) - 10) < 1e-9
    left = CameraMount(0, 0, 1, yaw_rad=math.radians(30)).rotation_vehicle_from_camera @ [0, 0, 1]
    assert left[1] > 0


def test_camera_vehicle_round_trip_numpy_and_torch():
    m = CameraMount(3.5, 0.1, 0.8, 0.01, 0.17, -0.02)
    pts = np.random.default_rng(1).normal(size=(7, 3))
    np.testing.assert_allclose(m.vehicle_to_camera(m.camera_to_vehicle(pts)), pts, atol=1e-12)
    t = torch.tensor(pts, dtype=torch.float32)
    assert torch.allclose(m.vehicle_to_camera(m.camera_to_vehicle(t)), t, atol=1e-5)
    # the camera centre maps to the mount position
    np.testing.assert_allclose(m.camera_to_vehicle(np.zeros(3)), [3.5, 0.1, 0.8])


def test_rotation_order_is_roll_then_pitch_then_yaw():
    r = rotation_xyz(0.1, 0.2, 0.3)
    rz = rotation_xyz(0, 0, 0.3)
    ry = rotation_xyz(0, 0.2, 0)
    rx = rotation_xyz(0.1, 0, 0)
    np.testing.assert_allclose(r, rz @ ry @ rx)
