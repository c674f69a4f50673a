"""Scenarios as data: the paper suite, validation, JSON round trip, random scenarios, worlds."""

import copy
import functools
import json

import numpy as np
import pytest

from fisheye_follow.errors import FisheyeFollowError
from fisheye_follow.protocol import EGO_CAR, FOLLOWING_POLICY, LEAD_CAR
from fisheye_follow.sim.road import PIECE_TYPES, MaterialRaster, ground_bounds
from fisheye_follow.sim.road_users import PASSING_CLEARANCE_M, path_clearance, timing_violations
from fisheye_follow.sim.scenario import (STOP_LINE_BEFORE_TURN_M, SUITE_PAPER, PlanItem, ScenarioSpec, build_world,
                                        get_scenario, phases_for_plan, plot_world_topdown, random_scenario, validate)
from fisheye_follow.sim.scene_types import Material
from fisheye_follow.sim.speed_profile import SpeedProfile

EVALUATION_NAMES = {"route", "route_dusk", "route_night", "route_rain", "roundabout", "right_angle", "u_turn",
                    "brake_3.5", "brake_5", "accel_10_20", "accel_0_20", "narrow", "dense"}


@functools.lru_cache(maxsize=None)
def world(name, seed=0):
    return build_world(name, seed)


def _profile(spec):
    return SpeedProfile.from_dicts(spec.lead_phases, spec.lead_initial_speed_mps)


def test_suite_has_every_evaluation_scenario():
    assert set(SUITE_PAPER) == EVALUATION_NAMES
    for spec in SUITE_PAPER.values():
        assert "paper" in spec.tags and spec.metrics and spec.description


@pytest.mark.parametrize("name", sorted(EVALUATION_NAMES))
def test_every_suite_scenario_builds(name):
    w = world(name)
    spec = w.spec
    assert w.lead_route.length > w.lead_start_s + float(w.lead_speed.distance_at(w.duration_s))
    # the ego starts behind the lead on its path, at the desired bumper gap
    s_ego, lat = w.lead_route.project(w.ego_start[:2])
    gap = w.lead_start_s - float(s_ego) - LEAD_CAR.rear_overhang_m - EGO_CAR.front_bumper_x_m
    assert abs(float(lat)) < 1e-6
    assert gap == pytest.approx(FOLLOWING_POLICY.desired_gap_m(spec.ego_initial_speed_mps), abs=1e-6)
    assert w.ego_start[3] == spec.ego_initial_speed_mps
    xmin, ymin, xmax, ymax = w.bounds
    assert xmin <= w.lead_route.xy[:, 0].min() and xmax >= w.lead_route.xy[:, 0].max()
    assert ymin <= w.lead_route.xy[:, 1].min() and ymax >= w.lead_route.xy[:, 1].max()
    ids = np.concatenate([w.static_props.box_id, w.static_props.cyl_id, w.static_props.ell_id])
    user_ids = [u.instance_id for u in w.road_users]
    assert 1 not in ids and 1 not in user_ids and not set(ids.tolist()) & set(user_ids)
    assert len(w.obstacle_footprints) == len(w.obstacle_kinds) == len(w.obstacle_ids)


@pytest.mark.parametrize("name", ["route", "roundabout", "right_angle", "u_turn", "narrow", "dense"])
def test_lead_swept_path_is_on_asphalt(name):
    w = world(name)
    raster = MaterialRaster(w.ground, ground_bounds(w.ground, 2.0), 0.1)
    s = np.arange(0.0, w.lead_route.length, 0.5)
    xy, h = w.lead_route.interpolate(s), w.lead_route.heading_at(s)
    n = np.stack([-np.sin(h), np.cos(h)], 1)
    road = [int(Material.ASPHALT), int(Material.MARKING_WHITE), int(Material.MARKING_YELLOW)]
    for f in (-0.9, 0.0, 0.9):  # inside the body's 0.95 m half width, clear of raster edge effects
        assert np.isin(raster.at(xy + f * n), road).all()


def test_route_is_the_paper_route():
    spec = SUITE_PAPER["route"]
    w = world("route")
    assert 1400 <= w.lead_route.length <= 1600
    kinds = [p.kind for p in w.road.pieces]
    assert kinds.count("intersection") == 2 and kinds.count("roundabout") == 1
    assert {p.params["direction"] for p in w.road.pieces if p.kind == "intersection"} == {"left", "right"}
    prof = _profile(spec)
    t = np.arange(0.0, spec.duration_s, 0.05)
    v, a = prof.speed_at(t), prof.accel_at(t)
    assert v.max() < 6.0 and np.abs(a).max() <= 1.5
    stops = [p for p in spec.lead_phases if p["speed_mps"] == 0.0]
    assert len(stops) == 2
    # the lead drives (almost) the whole route within the scenario
    assert w.lead_s_at(spec.duration_s) > w.lead_route.length - 40.0
    for name, tod, rain in (("route_dusk", "dusk", 0.0), ("route_night", "night", 0.0), ("route_rain", "day", 0.7)):
        other = SUITE_PAPER[name]
        assert other.conditions.time_of_day == tod and other.conditions.rain == rain
        assert other.route == spec.route and other.lead_phases == spec.lead_phases and "route_weather" in other.tags


@pytest.mark.parametrize("name", ["roundabout", "right_angle", "u_turn"])
def test_lateral_scenarios_drive_at_3_to_5_mps(name):
    spec = SUITE_PAPER[name]
    v = _profile(spec).speed_at(np.arange(0.0, spec.duration_s, 0.1))
    assert 3.0 <= v.min() and v.max() <= 5.0
    kind = {"roundabout": "roundabout", "right_angle": "intersection", "u_turn": "u_turn"}[name]
    w = world(name)
    s0, s1 = w.road.piece_ranges[[p.kind for p in w.road.pieces].index(kind)]
    assert w.lead_s_at(spec.duration_s) > s1 + 10.0  # the lead gets through the manoeuvre


@pytest.mark.parametrize("name,v", [("brake_3.5", 3.5), ("brake_5", 5.0)])
def test_braking_scenarios(name, v):
    spec = SUITE_PAPER[name]
    prof = _profile(spec)
    t = np.arange(0.0, spec.duration_s, 0.01)
    speed, acc = prof.speed_at(t), prof.accel_at(t)
    assert speed[0] == v and np.all(speed[t < 15.0] == v)
    assert acc.min() == pytest.approx(-6.0) and speed[-1] == 0.0
    assert (t[speed == 0.0][0] - 15.0) == pytest.approx(v / 6.0, abs=0.02)
    assert spec.duration_s - t[speed == 0.0][0] > 5.0  # time for both cars to stop and PBD to be measured


@pytest.mark.parametrize("name,v0", [("accel_10_20", 10 / 3.6), ("accel_0_20", 0.0)])
def test_acceleration_scenarios(name, v0):
    spec = SUITE_PAPER[name]
    prof = _profile(spec)
    t = np.arange(0.0, spec.duration_s, 0.01)
    speed, acc = prof.speed_at(t), prof.accel_at(t)
    assert speed[0] == pytest.approx(v0, abs=1e-3) and speed[-1] == pytest.approx(20 / 3.6, abs=1e-3)
    assert acc.max() == pytest.approx(2.5) and acc.min() >= 0.0
    assert spec.ego_initial_speed_mps == pytest.approx(v0, abs=1e-3)


def test_narrow_obstacles_20cm_from_the_swept_path():
    w = world("narrow")
    polys = [p for p, k in zip(w.obstacle_footprints, w.obstacle_kinds) if k.startswith("narrow_")]
    assert len(polys) >= 10
    for p in polys:
        pts = np.concatenate([a + np.linspace(0, 1, 50)[:, None] * (b - a) for a, b in zip(p, np.roll(p, -1, 0))])
        lat = np.abs(w.lead_route.project(pts)[1])
        assert lat.min() == pytest.approx(0.95 + 0.2, abs=0.01)


def test_dense_has_many_users_near_the_lead():
    w = world("dense")
    roles = [u.role for u in w.road_users]
    assert roles.count("crossing") >= 15 and len(roles) >= 40
    assert {u.kind for u in w.road_users} == {"pedestrian", "cyclist", "vehicle"}
    times = np.arange(0.0, w.duration_s, 0.05)
    for u in w.road_users:
        if u.role == "crossing":
            assert len(timing_violations(u, w.road, w.lead_s_at, times)) == 0
        else:
            assert path_clearance(u.kind, u.path, w.road, u.car_style) >= PASSING_CLEARANCE_M


def _arrays_of(w):
    out = [w.lead_route.xy, w.lead_speed.knot_t, w.lead_speed.knot_v, np.array(w.ego_start), np.array(w.bounds)]
    out += [p for p, _ in w.ground.polygons] + [q for q, *_ in w.ground.lines]
    out += [getattr(w.static_props, n) for n in w.static_props.__dataclass_fields__]
    out += list(w.obstacle_footprints)
    for u in w.road_users:
        out += [u.path.xy, np.array([u.instance_id, u.speed_mps, u.start_time_s]), np.array(u.rgb)]
    return out


def test_same_name_and_seed_give_the_same_world_bit_for_bit():
    a, b = world("dense"), build_world("dense", 0)
    arrs_a, arrs_b = _arrays_of(a), _arrays_of(b)
    assert len(arrs_a) == len(arrs_b)
    for x, y in zip(arrs_a, arrs_b):
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
    assert [m for _, m in a.ground.polygons] == [m for _, m in b.ground.polygons]
    assert a.obstacle_kinds == b.obstacle_kinds


def test_different_seeds_change_scenery_not_route():
    a, b = world("roundabout", 0), world("roundabout", 1)
    assert np.array_equal(a.lead_route.xy, b.lead_route.xy)
    assert all(np.array_equal(p, q) for (p, _), (q, _) in zip(a.ground.polygons, b.ground.polygons))
    assert not (len(a.static_props) == len(b.static_props)
                and np.array_equal(a.static_props.cyl_base, b.static_props.cyl_base))


@pytest.mark.parametrize("name", sorted(EVALUATION_NAMES))
def test_json_round_trip(name):
    spec = SUITE_PAPER[name]
    d = json.loads(json.dumps(spec.to_dict()))
    again = ScenarioSpec.from_dict(d)
    assert again.to_dict() == spec.to_dict()


def test_get_scenario():
    assert get_scenario("u_turn").to_dict() == SUITE_PAPER["u_turn"].to_dict()
    spec = get_scenario("u_turn")
    spec.route.append({"type": "straight", "length_m": 5})
    assert len(SUITE_PAPER["u_turn"].route) == 3  # a copy
    assert get_scenario("random_4").name == "random_4"
    with pytest.raises(FisheyeFollowError) as e:
        get_scenario("roundabout2")
    assert "unknown scenario 'roundabout2'" in str(e.value) and "brake_3.5" in str(e.value)


def _base():
    return copy.deepcopy(SUITE_PAPER["brake_5"].to_dict())


def _with(path, value):
    d = _base()
    node = d
    for key in path[:-1]:
        node = node[key]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return d


BAD_SPECS = [
    (("name",), "Brake 5", "scenario name must be"),
    (("duration_s",), -3.0, "'duration_s' must be in"),
    (("duration_s",), "long", "'duration_s' must be a finite number"),
    (("route", 0, "length_m"), 60.0, "the route is too short"),
    (("route",), KeyError, "missing required fields ['route']"),
    (("route", 0, "length_m"), 0, "route[0] (straight): 'length_m' must be > 0"),
    (("road", "lanes"), 4, "road: 'lanes' must be 1 or 2"),
    (("lead_phases", 1, "accel_mps2"), -6.0, "lead_phases[1]"),
    (("lead_phases",), [], "'lead_phases' must be a non-empty list"),
    (("lead_initial_speed_mps",), -1.0, "'lead_initial_speed_mps' must be in"),
    (("lead_start_s_m",), 3.0, "leaves no room for the ego"),
    (("ego_gap_m",), 0.1, "'ego_gap_m' must be in"),
    (("conditions", "time_of_day"), "noon", "'time_of_day' must be one of"),
    (("conditions", "rain"), 1.5, "'rain' must be in"),
    (("conditions", "fog"), 1.0, "conditions: unknown keys ['fog']"),
    (("scenery_density",), 9.0, "'scenery_density' must be in"),
    (("road_users", "crossing_pedestrians"), -2, "road_users: 'crossing_pedestrians' must be an integer"),
    (("narrow_obstacles",), {"start_m": 10.0, "end_m": 900.0}, "beyond the route's end"),
    (("tags",), "paper", "'tags' must be a list of strings"),
    (("start_pose",), [0, 0], "'start_pose' must be"),
    (("weather",), "sunny", "unknown keys ['weather']"),
]


@pytest.mark.parametrize("path,value,message", BAD_SPECS)
def test_bad_specs_raise_clear_errors(path, value, message):
    with pytest.raises(FisheyeFollowError) as e:
        ScenarioSpec.from_dict(_with(path, value))
    assert message in str(e.value)
    if path != ("name",):
        assert "'brake_5'" in str(e.value)  # names the scenario


def test_validate_checks_specs_made_in_code():
    spec = get_scenario("brake_5")
    spec.scenery_density = -1.0
    with pytest.raises(FisheyeFollowError, match="scenery_density"):
        validate(spec)
    with pytest.raises(FisheyeFollowError, match="seed"):
        build_world("brake_5", -1)


def test_phases_for_plan_stops_where_asked():
    items = [PlanItem(5.0, 100.0, 0, 1.0), PlanItem(0.0, 0, 4.0, 2.0), PlanItem(3.0, 150.0, 0, 1.0)]
    phases = phases_for_plan(items, 10.0, 5.0)
    prof = SpeedProfile.from_dicts(phases, 5.0)
    t = np.arange(0.0, prof.duration_s, 0.01)
    stopped = t[prof.speed_at(t) == 0.0]
    assert 10.0 + float(prof.distance_at(stopped[0])) == pytest.approx(100.0, abs=0.05)
    assert stopped[-1] - stopped[0] == pytest.approx(4.0, abs=0.02)
    with pytest.raises(FisheyeFollowError, match="not enough room"):
        phases_for_plan([PlanItem(10.0, 12.0, 0, 1.0), PlanItem(0.0, 0, 1.0, 1.0)], 10.0, 0.0)


def test_random_scenarios_vary_widely():
    specs = [random_scenario(seed) for seed in range(30)]
    assert random_scenario(7).to_dict() == specs[7].to_dict()  # deterministic
    kinds = {p["type"] for s in specs for p in s.route}
    assert kinds == set(PIECE_TYPES)
    assert {s.conditions.time_of_day for s in specs} == {"day", "dusk", "night"}
    assert any(s.conditions.rain > 0 for s in specs)
    assert {s.tags[1] for s in specs} == {"cruise", "stop_and_go", "emergency_stop", "sudden_accel"}
    assert any(s.road.has_markings for s in specs) and any(not s.road.has_markings for s in specs)
    assert any(s.road.lanes == 1 for s in specs) and any(s.road_users.total > 0 for s in specs)
    assert len({round(s.scenery_density, 2) for s in specs}) > 10
    for s in specs:
        json.loads(json.dumps(s.to_dict()))
        assert ScenarioSpec.from_dict(s.to_dict()).to_dict() == s.to_dict()


def test_junction_stops_halt_the_lead_at_the_stop_line_then_it_turns():
    from fisheye_follow.sim.road import build_road

    seed = next(i for i in range(60) if "junction_stop" in random_scenario(i).tags)
    spec = random_scenario(seed)
    assert spec.tags[1] in ("cruise", "stop_and_go")
    road = build_road(spec.route, spec.road)
    lines = [s0 + pc.params["approach_m"] - STOP_LINE_BEFORE_TURN_M
             for pc, (s0, _) in zip(road.pieces, road.piece_ranges) if pc.kind == "intersection"]
    w = build_world(spec, seed)
    t = np.arange(0.0, w.duration_s, 0.05)
    standing = t[w.lead_speed.speed_at(t) == 0.0]
    s_standing = np.array([w.lead_s_at(x) for x in standing])
    at_line = [abs(s_standing - x).min() < 0.5 for x in lines]  # (some lines have no stop)
    assert any(at_line)
    x = lines[at_line.index(True)]
    assert (abs(s_standing - x) < 0.5).sum() * 0.05 >= 1.0  # it stands there at least a second
    # the turn it stops for comes right after (its curvature starts within 12 m of the stop)
    k = np.abs(np.interp(np.arange(x, x + 12.0, 0.5), road.lead_path.s, road.lead_kappa))
    assert k.max() > 0.05
    # the tag is only given when the stop comes within the scenario (the duration is drawn apart)
    for spec in (random_scenario(i) for i in range(40)):
        if "junction_stop" in spec.tags:
            prof = SpeedProfile.from_dicts(spec.lead_phases, spec.lead_initial_speed_mps)
            assert prof.first_stop_s() < spec.duration_s - 1.0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_scenarios_build(seed):
    w = build_world(random_scenario(seed), seed)
    assert w.lead_route.length > w.lead_s_at(w.duration_s)
    raster = MaterialRaster(w.ground, ground_bounds(w.ground, 2.0), 0.1)
    s = np.arange(w.lead_start_s, w.lead_s_at(w.duration_s), 1.0)
    assert np.isin(raster.at(w.lead_route.interpolate(s)),
                   [int(Material.ASPHALT), int(Material.MARKING_WHITE)]).all()


def test_plot_world_topdown(tmp_path):
    out = tmp_path / "u_turn.png"
    plot_world_topdown(world("u_turn"), out, t_s=5.0)
    assert out.stat().st_size > 10_000
    zoom = tmp_path / "zoom.png"
    plot_world_topdown(world("u_turn"), zoom, region=(30.0, -10.0, 70.0, 30.0))
    assert zoom.stat().st_size > 5_000
