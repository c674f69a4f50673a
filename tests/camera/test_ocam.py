"""The OCam model: round trips, the OCamCalib reference formulas, resizing, the default sensor."""

import math

import numpy as np
import pytest
import torch

from fisheye_follow.camera import (DEFAULT_CALIB_PATH, OcamCamera, default_rig, derive_default_calibration,
                                   fit_invpol, read_calib_results)

# A second calibration, written independently of the default one: a 1280x960 fisheye with
# a visible affine skew, as OCamCalib reports for a real lens (the numbers have the magnitudes of a
# published 190-degree calibration), invpol fitted here.
SECOND_POL = (-3.468e02, 0.0, 1.2806e-03, -1.0375e-06, 1.8633e-09)


@pytest.fixture(scope="module")
def second_cam():
    cam = OcamCamera(pol=SECOND_POL, invpol=(1.0,), xc=478.6, yc=651.9, c=0.9998, d=-0.0015, e=0.0021,
                     height=960, width=1280)
    return cam.with_fitted_invpol()


@pytest.fixture(scope="module")
def default_cam():
    return read_calib_results(DEFAULT_CALIB_PATH, math.radians(109.0))


# --- the reference: OCamCalib's C functions transcribed point by point (row, col order) ---------
def ref_cam2world(point2d, cam):
    row, col = point2d
    invdet = 1.0 / (cam.c - cam.d * cam.e)
    xp = invdet * ((row - cam.xc) - cam.d * (col - cam.yc))
    yp = invdet * (-cam.e * (row - cam.xc) + cam.c * (col - cam.yc))
    r = math.sqrt(xp * xp + yp * yp)
    zp, r_i = cam.pol[0], 1.0
    for a in cam.pol[1:]:
        r_i *= r
        zp += r_i * a
    n = math.sqrt(xp * xp + yp * yp + zp * zp)
    return (xp / n, yp / n, zp / n)


def ref_world2cam(point3d, cam):
    x3, y3, z3 = point3d
    norm = math.sqrt(x3 * x3 + y3 * y3)
    if norm == 0:
        return (cam.xc, cam.yc)
    theta = math.atan(z3 / norm)
    rho, t_i = cam.invpol[0], 1.0
    for b in cam.invpol[1:]:
        t_i *= theta
        rho += t_i * b
    x, y = x3 / norm * rho, y3 / norm * rho
    return (x * cam.c + y * cam.d + cam.xc, x * cam.e + y + cam.yc)


def ocam_to_cam(v):  # OCam (X_o down, Y_o right, Z_o backward) -> camera (right, down, forward)
    return np.array([v[1], v[0], -v[2]])


def valid_grid(cam, step=4.0):
    """Valid pixel centres on a grid of the given step, the last row and column included."""
    us = np.unique(np.append(np.arange(0.0, cam.width, step), cam.width - 1.0))
    vs = np.unique(np.append(np.arange(0.0, cam.height, step), cam.height - 1.0))
    uu, vv = np.meshgrid(us, vs)
    px = np.stack([uu, vv], -1).reshape(-1, 2)
    _, valid = cam.cam2world(px)
    return px[valid]


@pytest.mark.parametrize("which", ["default", "second"])
def test_round_trip_below_0_01_px_over_valid_image(which, default_cam, second_cam):
    cam = default_cam if which == "default" else second_cam
    px = valid_grid(cam, step=2.0)
    assert len(px) > 10000
    rays, ok = cam.cam2world(px)
    assert ok.all() and np.isfinite(rays).all()
    back, ok2 = cam.world2cam(rays)
    assert ok2.all()
    err = np.linalg.norm(back - px, axis=-1)
    assert err.max() < 0.01, err.max()
    exact, _ = cam.world2cam(rays, exact=True)
    assert np.abs(exact - px).max() < 1e-6


def test_rays_are_unit_and_forward_axis_at_centre(default_cam):
    rays, ok = default_cam.cam2world(np.array([default_cam.centre_uv]))
    assert ok.all()
    np.testing.assert_allclose(rays[0], [0, 0, 1], atol=1e-12)
    rays, ok = default_cam.cam2world(valid_grid(default_cam, 37.0))
    np.testing.assert_allclose(np.linalg.norm(rays, axis=-1), 1.0, atol=1e-12)


def test_agrees_with_ocamcalib_reference_on_second_calibration(second_cam):
    rng = np.random.default_rng(0)
    px = valid_grid(second_cam, step=13.0)
    rays, _ = second_cam.cam2world(px)
    for (u, v), ray in zip(px[::7], rays[::7]):
        ref = ocam_to_cam(ref_cam2world((v, u), second_cam))
        np.testing.assert_allclose(ray, ref, atol=1e-12)
    pts = rng.normal(size=(500, 3)) * [3, 2, 1] + [0, 0, 0.3]
    uv, ok = second_cam.world2cam(pts)
    assert ok.sum() > 300
    for p, q, good in zip(pts, uv, ok):
        ocam_point = (p[1], p[0], -p[2])
        row, col = ref_world2cam(ocam_point, second_cam)
        if good:
            np.testing.assert_allclose(q, [col, row], atol=1e-9)


def test_exact_world2cam_is_a_root_of_the_polynomial(second_cam):
    rays, _ = second_cam.cam2world(valid_grid(second_cam, 29.0))
    uv, ok = second_cam.world2cam(rays, exact=True)
    # the exact radius solves n * pol(rho) - Z_o * rho = 0; compare with numpy's polynomial roots
    for ray, q in list(zip(rays, uv))[::11]:
        n, zo = math.hypot(ray[0], ray[1]), -ray[2]
        coeffs = np.array(second_cam.pol) * n
        coeffs[1] -= zo
        roots = np.roots(coeffs[::-1])
        real = roots[(abs(roots.imag) < 1e-9) & (roots.real >= 0)].real
        rho_ref = real.min()
        xp, yp = second_cam._unaffine(q[1] - second_cam.xc, q[0] - second_cam.yc)
        assert abs(math.hypot(xp, yp) - rho_ref) < 1e-6


def test_points_outside_fov_and_pixels_outside_circle_are_invalid(default_cam):
    cam = default_cam
    # the image corners are outside the 109 degree lens circle
    rays, ok = cam.cam2world(np.array([[0.0, 0.0], [cam.width - 1.0, cam.height - 1.0], [-3.0, 500.0]]))
    assert not ok.any() and np.isnan(rays).all()
    # straight behind and 120 degrees off-axis: invalid; 100 degrees: valid
    a = math.radians
    pts = np.array([[0, 0, -1.0], [math.sin(a(120)), 0, math.cos(a(120))], [math.sin(a(100)), 0, math.cos(a(100))],
                    [0, 0, 0.0]])
    uv, ok = cam.world2cam(pts)
    assert ok.tolist() == [False, False, True, False]
    assert np.isnan(uv[0]).all() and np.isfinite(uv[2]).all()


def test_torch_float32_float64_batch_shapes_and_gradients(default_cam):
    cam = default_cam
    px = torch.tensor(valid_grid(cam, 40.0)[:60].reshape(3, 4, 5, 2))
    for dtype, tol in ((torch.float64, 0.01), (torch.float32, 0.05)):
        p = px.detach().to(dtype).clone().requires_grad_(True)
        rays, ok = cam.cam2world(p)
        assert rays.shape == (3, 4, 5, 3) and rays.dtype == dtype and ok.shape == (3, 4, 5)
        back, ok2 = cam.world2cam(rays)
        assert back.dtype == dtype and bool(ok2.all())
        assert (back - p).abs().max().item() < tol
        back.sum().backward()
        assert torch.isfinite(p.grad).all()
        # the round trip is the identity, so its Jacobian is too: d(sum)/d(px) = 1
        assert torch.allclose(p.grad, torch.ones_like(p.grad), atol=1e-3 if dtype == torch.float64 else 5e-2)
    # numpy float32 in, float32 out
    rays32, _ = cam.cam2world(px.numpy().astype(np.float32))
    assert rays32.dtype == np.float32
    # the exact path is differentiable too
    pts = torch.tensor([[0.3, -0.2, 1.0]], dtype=torch.float64, requires_grad=True)
    uv, _ = cam.world2cam(pts, exact=True)
    uv.sum().backward()
    assert torch.isfinite(pts.grad).all() and pts.grad.abs().sum() > 0


def test_on_axis_point_is_differentiable(default_cam):
    pts = torch.tensor([[0.0, 0.0, 2.0]], dtype=torch.float64, requires_grad=True)
    uv, ok = default_cam.world2cam(pts)
    assert bool(ok.all())
    np.testing.assert_allclose(uv.detach().numpy()[0], default_cam.centre_uv, atol=1e-3)
    uv.sum().backward()
    assert torch.isfinite(pts.grad).all()


@pytest.mark.parametrize("size", [(384, 216), (320, 240), (1001, 777)])
def test_resized_model_is_exact(default_cam, size):
    cam = default_cam
    small = cam.resized(*size)
    sx, sy = size[0] / cam.width, size[1] / cam.height
    px_small = valid_grid(small, step=3.0)
    # the same physical point of the sensor in full-resolution pixels
    px_full = np.stack([(px_small[:, 0] + 0.5) / sx - 0.5, (px_small[:, 1] + 0.5) / sy - 0.5], -1)
    r_small, ok_s = small.cam2world(px_small)
    r_full, ok_f = cam.cam2world(px_full)
    assert ok_s.all() and ok_f.all()
    np.testing.assert_allclose(r_small, r_full, atol=1e-12)
    back, _ = small.world2cam(r_full)
    assert np.abs(back - px_small).max() < 0.01
    assert small.max_incidence_rad == cam.max_incidence_rad


def test_default_sensor_hfov_216(default_cam):
    fov = default_cam.fov_deg()
    assert abs(fov["horizontal"] - 216.0) < 1.0
    assert default_cam.width == 1920 and default_cam.height == 1080
    assert default_cam.pol[1] == 0.0 and default_cam.pol[0] < 0


def test_shipped_calibration_matches_its_derivation(default_cam):
    derived = derive_default_calibration()
    np.testing.assert_allclose(derived.pol, default_cam.pol, rtol=1e-9)
    np.testing.assert_allclose(derived.invpol, default_cam.invpol, rtol=1e-6)
    assert (derived.xc, derived.yc, derived.c, derived.d, derived.e) == pytest.approx(
        (default_cam.xc, default_cam.yc, default_cam.c, default_cam.d, default_cam.e))


def test_fit_invpol_meets_stated_accuracy(second_cam):
    coeffs = fit_invpol(second_cam.pol, second_cam.rho_max, max_error_px=1e-4)
    rho = np.linspace(0, second_cam.rho_max, 5000)
    theta = np.arctan2(np.polyval(np.array(second_cam.pol)[::-1], rho), rho)
    assert np.abs(np.polyval(coeffs[::-1], theta) - rho).max() < 1e-4
    with pytest.raises(ValueError, match="invpol fit reached"):
        fit_invpol(second_cam.pol, second_cam.rho_max, max_error_px=1e-14, max_degree=4)


def test_default_rig_maps_the_ground_consistently():
    rig = default_rig()
    # the camera is 0.80 m up and pitched 10 degrees down: ground points nearer than
    # 0.80 / tan(10 deg) = 4.54 m project below the distortion centre, farther ones above it
    for ahead, below in ((2.0, True), (8.0, False)):
        uv, ok = rig.project_vehicle_points(np.array([[ahead + rig.mount.x_m, 0.0, 0.0]]))
        assert ok.all() and (uv[0, 1] > rig.camera.centre_uv[1]) == below
    uv, ok = rig.project_vehicle_points(np.array([[8.0 + rig.mount.x_m, 0.0, 0.0]]))
    rays, ok = rig.pixel_rays_vehicle(uv)
    origin = rig.mount.position_vehicle_m
    t = -origin[2] / rays[0, 2]
    np.testing.assert_allclose(origin + t * rays[0], [8.0 + rig.mount.x_m, 0.0, 0.0], atol=1e-3)
    # left in the vehicle frame (y > 0) is left in the image (u < centre)
    uv, _ = rig.project_vehicle_points(np.array([[10.0, 3.0, 0.0]]))
    assert uv[0, 0] < rig.camera.centre_uv[0]
