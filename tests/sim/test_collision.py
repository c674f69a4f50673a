import math

import numpy as np
import pytest

from fisheye_follow.protocol import EGO_CAR, LEAD_CAR
from fisheye_follow.sim.collision import (all_collisions, box_footprint, car_footprint, circle_footprint,
                                          first_collision, penetration_depth, polygons_overlap, state_footprint)
from fisheye_follow.sim.vehicle_dynamics import VehicleState


def _square(cx, cy, side=2.0, yaw=0.0):
    return box_footprint(cx, cy, yaw, side, side)


def test_car_footprint_corners_hand_values():
    fp = car_footprint(0.0, 0.0, 0.0, EGO_CAR)
    # ego: 4.5 m long, 0.9 m rear overhang -> x from -0.9 to 3.6; 1.85 m wide
    np.testing.assert_allclose(fp, [[-0.9, -0.925], [3.6, -0.925], [3.6, 0.925], [-0.9, 0.925]])
    fp = car_footprint(10.0, 5.0, math.pi / 2, EGO_CAR, margin=0.1)
    # facing +y: the front bumper is 3.7 m up, the right side is +x
    np.testing.assert_allclose(fp, [[11.025, 4.0], [11.025, 8.7], [8.975, 8.7], [8.975, 4.0]], atol=1e-12)
    np.testing.assert_allclose(state_footprint(VehicleState(10.0, 5.0, math.pi / 2), EGO_CAR, 0.1), fp)


def test_footprint_is_counter_clockwise_with_the_right_area():
    fp = car_footprint(3.0, -1.0, 0.7, LEAD_CAR)
    x, y = fp[:, 0], fp[:, 1]
    signed_area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    assert signed_area == pytest.approx(LEAD_CAR.length_m * LEAD_CAR.width_m)


def test_axis_aligned_squares():
    a = _square(0.0, 0.0)
    assert polygons_overlap(a, _square(1.5, 0.0))  # 0.5 m overlap
    assert penetration_depth(a, _square(1.5, 0.0)) == pytest.approx(0.5)
    assert not polygons_overlap(a, _square(2.0, 0.0))  # edges touch: no collision
    assert penetration_depth(a, _square(2.0, 0.0)) == pytest.approx(0.0, abs=1e-12)
    assert not polygons_overlap(a, _square(2.0, 2.0))  # corners touch
    assert not polygons_overlap(a, _square(3.0, 0.5))
    assert penetration_depth(a, _square(3.0, 0.5)) == pytest.approx(-1.0)  # 1 m apart
    assert polygons_overlap(a, _square(0.2, -0.3, side=0.5))  # contained


def test_rotated_square_diamond():
    a = _square(0.0, 0.0)  # extends to x = 1
    half_diag = math.sqrt(2.0)
    # a diamond (square rotated 45 deg) whose left vertex is at x = 1 + eps
    assert not polygons_overlap(a, _square(1.0 + half_diag + 0.01, 0.0, yaw=math.pi / 4))
    assert polygons_overlap(a, _square(1.0 + half_diag - 0.01, 0.0, yaw=math.pi / 4))
    # the vertex-into-edge case is the classic one where bounding boxes overlap but shapes do not
    near_corner = _square(1.0 + half_diag / 2 + 0.05, 1.0 + half_diag / 2 + 0.05, yaw=math.pi / 4)
    assert not polygons_overlap(a, near_corner)


def test_cars_side_by_side_and_rotated():
    ego = car_footprint(0.0, 0.0, 0.0, EGO_CAR)
    # lead parked alongside with 10 cm between the sides
    side_gap = 0.5 * EGO_CAR.width_m + 0.5 * LEAD_CAR.width_m + 0.1
    assert not polygons_overlap(ego, car_footprint(0.0, side_gap, 0.0, LEAD_CAR))
    assert penetration_depth(ego, car_footprint(0.0, side_gap, 0.0, LEAD_CAR)) == pytest.approx(-0.1)
    # lead right ahead: its rear bumper 0.2 m past the ego front bumper vs 0.2 m into it
    x_touch = EGO_CAR.front_bumper_x_m + LEAD_CAR.rear_overhang_m
    assert not polygons_overlap(ego, car_footprint(x_touch + 0.2, 0.0, 0.0, LEAD_CAR))
    assert polygons_overlap(ego, car_footprint(x_touch - 0.2, 0.0, 0.0, LEAD_CAR))
    # a car crossing in front at 90 degrees: its right side is at x = 3.6 + 0.3 m, then at 3.6 - 0.3 m
    cross_x = EGO_CAR.front_bumper_x_m + 0.5 * LEAD_CAR.width_m
    assert not polygons_overlap(ego, car_footprint(cross_x + 0.3, -1.0, math.pi / 2, LEAD_CAR))
    assert polygons_overlap(ego, car_footprint(cross_x - 0.3, -1.0, math.pi / 2, LEAD_CAR))


def test_circle_footprint_contains_circle():
    poly = circle_footprint(1.0, 2.0, 0.3)
    d = np.linalg.norm(poly - [1.0, 2.0], axis=1)
    assert d.min() >= 0.3
    # a pedestrian 0.25 m from the ego's side (beyond the circle) misses, 0.25 m inside hits
    ego = car_footprint(0.0, 0.0, 0.0, EGO_CAR)
    assert not polygons_overlap(ego, circle_footprint(1.0, 0.925 + 0.3 + 0.05, 0.3))
    assert polygons_overlap(ego, circle_footprint(1.0, 0.925 + 0.3 - 0.05, 0.3))


def test_first_collision_order_and_none():
    ego = car_footprint(0.0, 0.0, 0.0, EGO_CAR)
    others = [("far", _square(30.0, 0.0)), ("ped", circle_footprint(3.7, 0.0, 0.3)),
              ("lead", car_footprint(4.0, 0.0, 0.0, LEAD_CAR))]
    assert first_collision(ego, others) == "ped"
    assert all_collisions(ego, others) == ["ped", "lead"]
    assert first_collision(ego, others[:1]) is None
    assert first_collision(ego, []) is None
