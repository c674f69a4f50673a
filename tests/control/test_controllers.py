import math

import numpy as np
import pytest

from fisheye_follow.control.longitudinal import gap_policy_accel, jerk_limited
from fisheye_follow.control.pure_pursuit import (arc_length_to_end, points_along_path, pure_pursuit_steer,
                                                 target_on_path)
from fisheye_follow.protocol import FOLLOWING_POLICY


def test_pure_pursuit_reproduces_a_circle():
    r, wheelbase = 12.0, 2.65
    a = np.linspace(0, 1.2, 300)
    path = np.stack([r * np.sin(a), r - r * np.cos(a)], 1)  # left circle through the rear axle
    target = target_on_path(path, 5.0)
    assert abs(np.hypot(*target) - 5.0) < 1e-4
    steer = pure_pursuit_steer(target, wheelbase)
    assert abs(steer - math.atan(wheelbase / r)) < 1e-4


def test_target_on_path_edge_cases():
    assert target_on_path(np.zeros((0, 2)), 3.0) is None
    short = np.array([[0.5, 0.0], [1.0, 0.0]])
    np.testing.assert_allclose(target_on_path(short, 3.0), [1.0, 0.0])
    # points behind the closest one are ignored
    path = np.array([[-5.0, 0.0], [-1.0, 0.0], [0.0, 0.0], [4.0, 1.0]])
    assert target_on_path(path, 3.0)[0] > 0


def test_points_along_a_path_start_at_the_rear_axles_projection_and_keep_arc_length():
    # a straight path 1 m to the left, from behind the car: the projection is (0, 1)
    path = np.stack([np.linspace(-5.0, 5.0, 11), np.ones(11)], 1)
    np.testing.assert_allclose(points_along_path(path, np.array([1.0, 2.5, 8.0])),
                               [[0.0, 1.0], [1.0, 1.0], [2.5, 1.0], [8.0, 1.0]], atol=1e-12)  # on past its end
    # a path that begins ahead of the car is joined to it by a straight line
    ahead = np.array([[3.0, 4.0], [3.0, 10.0]])
    np.testing.assert_allclose(points_along_path(ahead, np.array([5.0, 7.0])), [[0, 0], [3, 4], [3, 6]], atol=1e-12)
    # a left circle through the rear axle: the points are on it, at the arc lengths asked for
    r = 10.0
    phi = np.linspace(-0.5, 1.5, 401)
    circle = np.stack([r * np.sin(phi), r * (1 - np.cos(phi))], 1)
    s = np.array([2.0, 6.0, 12.0])
    got = points_along_path(circle, s)
    np.testing.assert_allclose(got[1:], np.stack([r * np.sin(s / r), r * (1 - np.cos(s / r))], 1), atol=2e-3)
    # a single point straight ahead; a degenerate path of one point at the car
    np.testing.assert_allclose(points_along_path(np.array([[4.0, 0.0]]), np.array([1.0])), [[0, 0], [1, 0]])
    np.testing.assert_allclose(points_along_path(np.zeros((1, 2)), np.array([2.0])), [[0, 0], [2, 0]])


def test_arc_length_to_end_runs_from_the_rear_axles_projection():
    # a straight path 1 m to the left from behind the car: from its projection (0, 1) to x = 5
    path = np.stack([np.linspace(-5.0, 5.0, 11), np.ones(11)], 1)
    assert arc_length_to_end(path) == pytest.approx(5.0)
    # a path that begins ahead: the straight line to its start counts
    assert arc_length_to_end(np.array([[3.0, 4.0], [3.0, 10.0]])) == pytest.approx(11.0)
    # a left circle through the rear axle, a third of it ahead: the arc, not the chord
    r, phi = 10.0, np.linspace(-0.5, 2 * np.pi / 3, 801)
    circle = np.stack([r * np.sin(phi), r * (1 - np.cos(phi))], 1)
    assert arc_length_to_end(circle) == pytest.approx(r * 2 * np.pi / 3, rel=1e-4)
    assert np.hypot(*circle[-1]) == pytest.approx(r * np.sqrt(3))  # the chord is 17% shorter
    assert arc_length_to_end(np.zeros((1, 2))) == 0.0


def test_gap_law_signs_and_safety_brake():
    v = 5.0
    d = FOLLOWING_POLICY.desired_gap_m(v)
    a, safety = gap_policy_accel(d, v, v, 0.0)
    assert abs(a) < 1e-9 and not safety
    assert gap_policy_accel(d + 2, v, v, 0.0)[0] > 0
    assert gap_policy_accel(d - 2, v, v, 0.0)[0] < 0
    # the lead slams on the brakes at the desired gap: the comfortable maximum is enough
    a, safety = gap_policy_accel(d, v, v, -6.0)
    assert not safety and a == -3.0
    # ... but 2 m closer it is not: a safety brake beyond the comfortable deceleration
    a, safety = gap_policy_accel(d - 2, v, v, -6.0)
    assert safety and a < -3.0
    # standing behind a stopped lead: hold the brake, do not creep
    a, _ = gap_policy_accel(4.5, 0.0, 0.0, 0.0)
    assert a < 0


def test_jerk_limit():
    assert jerk_limited(0.0, 3.0, 0.05, 2.0) == 0.1
    assert jerk_limited(0.0, -3.0, 0.05, 2.0) == -0.1
    assert jerk_limited(1.0, 1.05, 0.05, 2.0) == 1.05


def test_a_smoothed_path_softens_a_kink_keeps_its_ends_and_leaves_a_line_and_a_wide_circle_nearly_alone():
    from fisheye_follow.control.pure_pursuit import smoothed_path

    x = np.arange(0.0, 10.01, 0.5)
    line = np.stack([x, 0.3 * x], 1)
    np.testing.assert_allclose(smoothed_path(line, 3.0), line, atol=1e-12)  # a straight line stays
    step = np.stack([x, np.where(x < 5.0, 0.0, 0.4)], 1)  # 0.4 m sideways within half a metre
    soft = smoothed_path(step, 3.0)
    np.testing.assert_array_equal(soft[[0, -1]], step[[0, -1]])  # the ends stay
    rise = np.diff(soft[:, 1])
    assert rise.max() < 0.4 / 3 + 1e-9 and rise.min() >= -1e-12  # spread over the window, still monotone
    assert soft[3, 1] == 0.0 and soft[-4, 1] == pytest.approx(0.4)  # a window away the kink is not felt
    th = np.arange(0.0, np.pi, 0.5 / 8.0)  # a half circle of 8 m radius, points 0.5 m apart
    circle = 8.0 * np.stack([np.sin(th), 1.0 - np.cos(th)], 1)
    r = np.hypot(smoothed_path(circle, 3.0)[:, 0], smoothed_path(circle, 3.0)[:, 1] - 8.0)
    assert np.all(r <= 8.0 + 1e-9) and r.min() > 8.0 - 0.07  # cut inside by less than 7 cm
    assert smoothed_path(step, 0.0) is not None and np.array_equal(smoothed_path(step, 0.0), step)
    np.testing.assert_array_equal(smoothed_path(step[:2], 3.0), step[:2])
