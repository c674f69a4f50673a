"""Moving road users: motion, shapes, the crossing timing rule and passing clearance."""

import math

import numpy as np
import pytest

from fisheye_follow.errors import FisheyeFollowError
from fisheye_follow.sim.path import Polyline
from fisheye_follow.sim.road import RoadStyle, build_road
from fisheye_follow.sim.road_users import (CROSSING_CLEARANCE_M, LEAD_HALF_WIDTH_M, PASSING_CLEARANCE_M,
                                           PROTECT_RADIUS_M, RoadUser, RoadUsersSpec, lead_arc_length,
                                           path_clearance, plan_road_users, timing_violations)
from fisheye_follow.sim.scene_types import InstanceClass
from fisheye_follow.sim.speed_profile import SpeedProfile
from fisheye_follow.protocol import EGO_CAR, LEAD_CAR

PIECES = [{"type": "straight", "length_m": 120}, {"type": "arc", "radius_m": 100, "angle_deg": 25},
          {"type": "straight", "length_m": 120}]
STYLE = {"lanes": 2, "lane_width_m": 3.5, "sidewalk_m": 3.0, "bike_lane_m": 2.5, "centre_line": "yellow"}
DURATION = 50.0


@pytest.fixture(scope="module")
def setup():
    road = build_road(PIECES, RoadStyle.from_dict(STYLE))
    profile = SpeedProfile.from_dicts([{"speed_mps": 4.0, "duration_s": 20},
                                       {"speed_mps": 0.0, "accel_mps2": 2.0, "duration_s": 5},
                                       {"speed_mps": 4.0, "accel_mps2": 1.5, "duration_s": 30}], 4.0)
    spec = RoadUsersSpec(crossing_pedestrians=14, crossing_cyclists=6, passing_pedestrians=12, passing_cyclists=12,
                         oncoming_vehicles=3)
    users = plan_road_users(road, profile, 15.0, spec, np.random.default_rng(5), DURATION, first_id=40)
    return road, profile, users


def _dist_to_path(points, path_xy, margin_m=8.0):
    """Brute force: distance from each point to the polyline and the arc length of the closest point
    (only segments within ``margin_m`` of the points' bounding box are considered)."""
    s_all = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path_xy, axis=0), axis=1))])
    a, b = path_xy[:-1], path_xy[1:]
    lo, hi = points.min(0) - margin_m, points.max(0) + margin_m
    keep = np.all((a >= lo) & (a <= hi), axis=1) | np.all((b >= lo) & (b <= hi), axis=1)
    if not keep.any():
        return np.full(len(points), np.inf), np.zeros(len(points))
    a, b, s0, seg = a[keep], b[keep], s_all[:-1][keep], np.diff(s_all)[keep]
    ab = b - a
    dist, arc = [], []
    for chunk in np.array_split(points, max(1, len(points) // 100)):
        t = np.clip(((chunk[:, None] - a[None]) * ab[None]).sum(-1) / (ab * ab).sum(-1)[None], 0, 1)
        d = np.linalg.norm(chunk[:, None] - (a[None] + t[..., None] * ab[None]), axis=-1)
        k = d.argmin(1)
        rows = np.arange(len(chunk))
        dist.append(d[rows, k])
        arc.append(s0[k] + t[rows, k] * seg[k])
    return np.concatenate(dist), np.concatenate(arc)


def _edge_points(poly, step=0.05):
    out = []
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        out.append(a + np.linspace(0, 1, n, endpoint=False)[:, None] * (b - a))
    return np.concatenate(out)


def test_counts_ids_and_roles(setup):
    road, profile, users = setup
    roles = [u.role for u in users]
    assert roles.count("crossing") >= 12
    assert roles.count("passing") + roles.count("oncoming") >= 15
    assert {u.kind for u in users} == {"pedestrian", "cyclist", "vehicle"}
    ids = [u.instance_id for u in users]
    assert len(set(ids)) == len(ids) and min(ids) >= 40 and 1 not in ids


def test_crossings_respect_the_timing_rule(setup):
    """Independent check: whenever a crossing user is within 1.5 m of the lead's swept path, neither
    the lead nor an ego 4-12 m behind it has any part within 12 m of that point along the path."""
    road, profile, users = setup
    lead_s = lead_arc_length(profile, 15.0)
    times = np.arange(0.0, DURATION, 0.05)
    checked = 0
    for u in (u for u in users if u.role == "crossing"):
        assert len(timing_violations(u, road, lead_s, times)) == 0
        centres = np.array([u.pose_at(t)[:2] for t in times])
        d_centre, _ = _dist_to_path(centres, road.lead_path.xy, 4.0)
        for t in times[d_centre < LEAD_HALF_WIDTH_M + CROSSING_CLEARANCE_M + 1.0]:  # footprints reach < 1 m
            pts = _edge_points(u.footprint_at(t), 0.02)
            d, s = _dist_to_path(pts, road.lead_path.xy, 4.0)
            if d.min() >= LEAD_HALF_WIDTH_M + CROSSING_CLEARANCE_M:
                continue
            checked += 1
            s_n = s[d.argmin()]
            sl = float(lead_s(t))
            lead_body = (sl - LEAD_CAR.rear_overhang_m, sl + LEAD_CAR.front_bumper_x_m)
            for gap in np.linspace(4.0, 12.0, 9):
                ego_ref = sl - LEAD_CAR.rear_overhang_m - gap - EGO_CAR.front_bumper_x_m
                ego_body = (ego_ref - EGO_CAR.rear_overhang_m, ego_ref + EGO_CAR.front_bumper_x_m)
                for lo, hi in (lead_body, ego_body):
                    assert hi < s_n - PROTECT_RADIUS_M or lo > s_n + PROTECT_RADIUS_M, (u.kind, t, s_n, sl, gap)
    assert checked > 50  # the crossings do cross the lead's path during the scenario


def test_crossings_happen_near_the_cars_in_time(setup):
    """Crossings are not scheduled uselessly far from the lead: most are within 15 s of it passing."""
    road, profile, users = setup
    lead_s = lead_arc_length(profile, 15.0)
    times = np.arange(0.0, DURATION, 0.1)
    s_lead = lead_s(times)
    gaps = []
    for u in (u for u in users if u.role == "crossing"):
        mid = u.path.interpolate(0.5 * u.path.length)
        s_c = road.lead_path.project(mid)[0]
        t_cross = u.start_time_s + 0.5 * u.path.length / u.speed_mps
        t_lead = times[np.argmin(np.abs(s_lead - s_c))]
        gaps.append(abs(t_cross - t_lead))
    assert np.median(gaps) < 15.0


def test_passing_users_keep_lateral_clearance(setup):
    road, profile, users = setup
    for u in (u for u in users if u.role in ("passing", "oncoming")):
        assert path_clearance(u.kind, u.path, road, u.car_style) >= PASSING_CLEARANCE_M
        for t in np.linspace(0.0, DURATION, 26):
            d, _ = _dist_to_path(_edge_points(u.footprint_at(t), 0.1), road.lead_path.xy)
            assert d.min() >= LEAD_HALF_WIDTH_M + PASSING_CLEARANCE_M - 1e-6


def test_users_do_not_run_into_each_other(setup):
    road, profile, users = setup
    times = np.arange(0.0, DURATION, 0.25)
    from fisheye_follow.sim.collision import polygons_overlap
    for t in times:
        here = [u for u in users if u.present_at(t)]
        fps = [u.footprint_at(t) for u in here]
        c = np.array([f.mean(0) for f in fps])
        close = np.linalg.norm(c[:, None] - c[None], axis=-1) < 6.0
        for a, b in zip(*np.nonzero(np.triu(close, 1))):
            assert not polygons_overlap(fps[a], fps[b]), (here[a].kind, here[b].kind, t)


def test_only_crossing_users_wait_and_stay(setup):
    road, profile, users = setup
    for u in users:
        t_end = u.start_time_s + u.path.length / u.speed_mps
        if u.role == "crossing":
            assert u.persistent and u.present_at(u.start_time_s - 5.0) and u.present_at(t_end + 5.0)
        else:  # passing users are there only while they move
            assert not u.present_at(u.start_time_s - 0.1) and not u.present_at(t_end + 0.1)
            assert u.present_at(0.5 * (u.start_time_s + t_end))
            assert len(u.primitives_at(t_end + 1.0)) == 0 and len(u.primitives_at(u.start_time_s + 0.1)) > 0


def test_motion_waits_moves_and_stops():
    path = Polyline.from_points([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    u = RoadUser("pedestrian", 5, path, 2.0, 3.0, (0.2, 0.3, 0.4), "crossing")
    assert u.pose_at(0.0) == pytest.approx((0.0, 0.0, 0.0))
    assert u.pose_at(3.0) == pytest.approx((0.0, 0.0, 0.0))
    assert u.pose_at(5.5) == pytest.approx((5.0, 0.0, 0.0))
    x, y, yaw = u.pose_at(9.0)
    assert (x, y) == pytest.approx((10.0, 2.0)) and yaw == pytest.approx(math.pi / 2)
    assert u.pose_at(100.0)[:2] == pytest.approx((10.0, 10.0))
    assert u.is_moving(4.0) and not u.is_moving(2.0) and not u.is_moving(100.0)
    fp = u.footprint_at(5.5)
    assert fp.mean(0) == pytest.approx([5.0, 0.0]) and np.ptp(fp[:, 0]) == pytest.approx(0.5)


@pytest.mark.parametrize("kind,cls", [("pedestrian", InstanceClass.PEDESTRIAN), ("cyclist", InstanceClass.CYCLIST)])
def test_shapes_are_animated(kind, cls):
    path = Polyline.from_points([[0.0, 0.0], [30.0, 0.0]])
    u = RoadUser(kind, 9, path, 1.5, 0.0, (0.7, 0.1, 0.1))
    a, b = u.primitives_at(1.0), u.primitives_at(1.3)
    assert np.all(a.box_id == 9) and np.all(a.box_class == int(cls))
    moved = a.box_centre - a.box_centre.mean(0)
    moved_b = b.box_centre - b.box_centre.mean(0)
    assert not np.allclose(moved, moved_b)  # legs / pedals move relative to the body
    assert a.box_centre[:, 0].mean() == pytest.approx(1.5, abs=0.3)


def test_vehicle_footprint_uses_the_rear_axle(setup):
    road, profile, users = setup
    v = next(u for u in users if u.kind == "vehicle")
    x, y, yaw = v.pose_at(10.0)
    fp = v.footprint_at(10.0)
    d = np.array([math.cos(yaw), math.sin(yaw)])
    along = (fp - [x, y]) @ d
    assert along.min() == pytest.approx(-v.car_style.rear_overhang_m)
    assert along.max() == pytest.approx(v.car_style.length_m - v.car_style.rear_overhang_m)
    prims = v.primitives_at(10.0)
    assert np.all(prims.box_class == int(InstanceClass.VEHICLE)) and np.all(prims.box_id == v.instance_id)


def test_same_seed_same_users():
    road = build_road(PIECES, RoadStyle.from_dict(STYLE))
    profile = SpeedProfile.from_dicts([{"speed_mps": 4.0, "duration_s": 40}], 4.0)
    spec = RoadUsersSpec(crossing_pedestrians=5, passing_cyclists=5)
    a = plan_road_users(road, profile, 15.0, spec, np.random.default_rng(1), 40.0)
    b = plan_road_users(road, profile, 15.0, spec, np.random.default_rng(1), 40.0)
    assert [(u.kind, u.instance_id, u.start_time_s, u.speed_mps) for u in a] == \
        [(u.kind, u.instance_id, u.start_time_s, u.speed_mps) for u in b]
    assert all(np.array_equal(p.path.xy, q.path.xy) for p, q in zip(a, b))


def test_no_bike_lane_no_sidewalk_still_places_users():
    road = build_road(PIECES, RoadStyle.from_dict({"lanes": 1, "lane_width_m": 4.0, "centre_line": "none",
                                                   "curb": False, "sidewalk_m": 0.0, "shoulder_m": 1.0}))
    profile = SpeedProfile.from_dicts([{"speed_mps": 3.0, "duration_s": 60}], 3.0)
    users = plan_road_users(road, profile, 15.0, RoadUsersSpec(crossing_pedestrians=4, passing_pedestrians=4,
                                                              oncoming_vehicles=2),
                            np.random.default_rng(2), 60.0)
    assert sum(u.role == "crossing" for u in users) >= 3
    assert not any(u.kind == "vehicle" for u in users)  # a one-lane road has no opposite lane


@pytest.mark.parametrize("d,message", [
    ({"crossing_pedestrians": -1}, "must be an integer in [0, 300]"),
    ({"crossing_pedestrians": 2.5}, "must be an integer"),
    ({"joggers": 3}, "unknown keys ['joggers']"),
    ("many", "must be a dict"),
])
def test_bad_road_user_specs(d, message):
    with pytest.raises(FisheyeFollowError) as e:
        RoadUsersSpec.from_dict(d)
    assert message in str(e.value)


def test_lead_id_is_reserved():
    road = build_road(PIECES, RoadStyle())
    with pytest.raises(FisheyeFollowError, match="1 is the lead's"):
        plan_road_users(road, SpeedProfile.from_dicts([{"speed_mps": 3.0, "duration_s": 5}]), 15.0,
                        RoadUsersSpec(), np.random.default_rng(0), 5.0, first_id=1)
