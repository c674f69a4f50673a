import math

import numpy as np
import pytest

from fisheye_follow.protocol import ACTUATOR_LIMITS, DT_S, EGO_CAR
from fisheye_follow.sim.odometry import (Odometry, OdometryNoise, compose_pose, inverse_transform_points,
                                         invert_pose, relative_pose, transform_points, true_motion)
from fisheye_follow.sim.vehicle_dynamics import Command, VehicleDynamics, VehicleState


# ----------------------------------------------------------------- SE(2) helpers
def test_transform_points_hand_values():
    pose = (1.0, 2.0, math.pi / 2)  # car at (1, 2) looking along +y
    # 1 m ahead of the car is (1, 3); 1 m to its left is (0, 2)
    np.testing.assert_allclose(transform_points(pose, [[1.0, 0.0], [0.0, 1.0]]), [[1.0, 3.0], [0.0, 2.0]],
                               atol=1e-12)
    np.testing.assert_allclose(inverse_transform_points(pose, [[1.0, 3.0], [0.0, 2.0]]), [[1.0, 0.0], [0.0, 1.0]],
                               atol=1e-12)
    pose = (0.0, 0.0, math.pi / 4)
    np.testing.assert_allclose(transform_points(pose, [2.0, 0.0]), [math.sqrt(2), math.sqrt(2)], atol=1e-12)


def test_relative_pose_hand_values():
    ego = (10.0, 5.0, math.pi / 2)
    lead = (10.0, 15.0, math.pi / 2 + 0.1)
    assert relative_pose(ego, lead) == pytest.approx((10.0, 0.0, 0.1))
    # a point 3 m to the ego's right (world +x when looking along +y)
    assert relative_pose(ego, (13.0, 5.0, 0.0)) == pytest.approx((0.0, -3.0, -math.pi / 2))
    # the yaw difference is wrapped
    assert relative_pose((0, 0, 3.0), (0, 0, -3.0))[2] == pytest.approx(2 * math.pi - 6.0)


def test_compose_invert_roundtrip():
    a, b = (1.0, -2.0, 0.7), (3.0, 0.5, -1.2)
    ab = compose_pose(a, b)
    assert relative_pose(a, ab) == pytest.approx(b)
    ident = compose_pose(a, invert_pose(a))
    assert ident == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    pts = np.random.default_rng(0).normal(size=(5, 3, 2))
    np.testing.assert_allclose(inverse_transform_points(a, transform_points(a, pts)), pts, atol=1e-12)


def test_true_motion_on_arc():
    r, dth = 10.0, 0.2
    prev = VehicleState(r, 0.0, math.pi / 2)
    cur = VehicleState(r * math.cos(dth), r * math.sin(dth), math.pi / 2 + dth)
    dist, dyaw = true_motion(prev, cur)
    assert dist == pytest.approx(r * dth, rel=1e-12)
    assert dyaw == pytest.approx(dth)


# ----------------------------------------------------------------------- sensors
def _drive(seconds, steer_fn, v0=5.0):
    """True states of the ego driving at ~v0 with a steering pattern."""
    dyn = VehicleDynamics(EGO_CAR, ACTUATOR_LIMITS, DT_S, VehicleState(0.0, 0.0, 0.0, v_mps=v0))
    states = [dyn.state]
    for k in range(int(round(seconds / DT_S))):
        states.append(dyn.step(Command(0.0, steer_fn(k * DT_S))))
    return states


WIGGLE = _drive(60.0, lambda t: 0.15 * math.sin(0.3 * t))


def _odometry_run(seed, states, noise=OdometryNoise()):
    odo = Odometry(seed, noise)
    s0 = states[0]
    odo.reset(s0.x_m, s0.y_m, s0.yaw_rad, true_state=s0)
    return [odo.update(s, DT_S) for s in states[1:]]


def test_perfect_odometry_reproduces_truth():
    readings = _odometry_run(0, WIGGLE, OdometryNoise.none())
    truth = WIGGLE[-1]
    x, y, yaw = readings[-1].pose_odom
    assert readings[-1].t == pytest.approx(60.0)
    assert math.hypot(x - truth.x_m, y - truth.y_m) < 0.01  # over 300 m of varying curvature
    assert yaw == pytest.approx(truth.yaw_rad, abs=1e-6)
    assert readings[100].speed_mps == pytest.approx(5.0, abs=1e-6)


def test_drift_grows_but_stays_realistic_over_60s():
    err10, err60, yaw60, rel1s = [], [], [], []
    k10 = int(10.0 / DT_S)
    for seed in range(20):
        readings = _odometry_run(seed, WIGGLE)
        for k, errs in ((k10, err10), (len(readings), err60)):
            x, y, _ = readings[k - 1].pose_odom
            errs.append(math.hypot(x - WIGGLE[k].x_m, y - WIGGLE[k].y_m))
        yaw60.append(readings[-1].pose_odom[2] - WIGGLE[-1].yaw_rad)
        # motion over the last second, in the car's own frame: what agents actually use
        k1 = len(readings) - int(1.0 / DT_S)
        odo_rel = relative_pose(readings[k1 - 1].pose_odom, readings[-1].pose_odom)
        true_rel = relative_pose(WIGGLE[k1].pose, WIGGLE[-1].pose)
        rel1s.append(math.hypot(odo_rel[0] - true_rel[0], odo_rel[1] - true_rel[1]))
    err10, err60 = np.array(err10), np.array(err60)
    assert err60.mean() > 3.0 * err10.mean()  # drift grows with time and distance
    assert err10.mean() > 0.01  # there is drift at all
    assert err60.mean() < 0.08 * 300.0  # a few percent of the 300 m driven
    # heading drift from a ~0.002 rad/s bias: ~0.1 rad in a minute, never wild
    assert 0.04 < np.std(yaw60) < 0.25 and np.max(np.abs(yaw60)) < 0.5
    assert max(rel1s) < 0.1  # short-term relative motion is accurate to centimetres


def test_noise_is_seeded_and_reset_replays():
    a = [r.speed_mps for r in _odometry_run(3, WIGGLE[:50])]
    b = [r.speed_mps for r in _odometry_run(3, WIGGLE[:50])]
    c = [r.speed_mps for r in _odometry_run(4, WIGGLE[:50])]
    assert a == b and a != c
    noisy = np.array(a)
    assert 0.005 < noisy.std() < 0.1  # ~0.02 m/s of white noise on top of a constant 5 m/s


def test_standstill_reads_zero_speed_and_only_gyro_errors():
    still = [VehicleState(2.0, 3.0, 1.0)] * 201
    readings = _odometry_run(1, still)
    assert all(r.speed_mps == 0.0 for r in readings)
    x, y, yaw = readings[-1].pose_odom
    assert (x, y) == (2.0, 3.0)  # no ticks, no translation
    assert 0.0 < abs(yaw - 1.0) < 0.1  # heading creeps by the gyro bias over 10 s
    rates = np.array([r.yaw_rate_radps for r in readings])
    assert 0.001 < rates.std() < 0.02


def test_first_update_without_reference_does_not_move():
    odo = Odometry(0)
    r = odo.update(VehicleState(5.0, 5.0, 0.0, v_mps=3.0), DT_S)
    assert r.t == 0.0 and r.pose_odom == (0.0, 0.0, 0.0)
    assert r.speed_mps == pytest.approx(3.0, abs=0.1)
    r = odo.update(VehicleState(5.15, 5.0, 0.0, v_mps=3.0), DT_S)
    assert r.t == pytest.approx(DT_S) and r.pose_odom[0] == pytest.approx(0.15, abs=0.01)
