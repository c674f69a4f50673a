"""Roads built from pieces: chaining, junction geometry, ground layers, validation."""

import math

import numpy as np
import pytest

from fisheye_follow.errors import FisheyeFollowError
from fisheye_follow.sim.path import wrap_angle
from fisheye_follow.sim.road import (CENTRE_DASH, CHUNK_M, SAMPLE_STEP_M, MaterialRaster, RoadStyle, SegmentIndex,
                                     build_road, ground_bounds, parse_route, piece_starts_m, route_length_m)
from fisheye_follow.sim.scene_types import Material

MIXED = [
    {"type": "straight", "length_m": 30},
    {"type": "arc", "radius_m": 25, "angle_deg": -60, "transition_m": 10},
    {"type": "straight", "length_m": 20},
    {"type": "narrow", "length_m": 30, "width_m": 3.4, "offset_m": 0.2, "taper_m": 6},
    {"type": "s_curve", "radius_m": 40, "angle_deg": 25, "first": "left", "transition_m": 5},
    {"type": "intersection", "direction": "right", "approach_m": 20, "exit_m": 20},
    {"type": "clothoid", "length_m": 15, "curvature_end_1pm": 0.03},
    {"type": "clothoid", "length_m": 15, "curvature_end_1pm": 0.0},
    {"type": "roundabout", "exit_deg": 90, "approach_m": 20, "exit_m": 20},
    {"type": "straight", "length_m": 70},
    {"type": "u_turn", "direction": "left"},
    {"type": "straight", "length_m": 20},
]


@pytest.fixture(scope="module")
def mixed():
    return build_road(MIXED, RoadStyle())


def test_samples_are_dense_and_heading_is_continuous(mixed):
    step = np.diff(mixed.lead_path.s)
    assert step.max() <= SAMPLE_STEP_M + 1e-9 and step.min() > 0
    dh = np.abs(wrap_angle(np.diff(mixed.lead_heading)))
    # the heading changes by at most the curvature times the step: no kinks anywhere, junctions included
    assert np.all(dh <= np.abs(mixed.lead_kappa).max() * SAMPLE_STEP_M + 1e-9)
    seg_heading = np.arctan2(*np.diff(mixed.lead_path.xy, axis=0).T[::-1])
    mid = 0.5 * (mixed.lead_heading[1:] + mixed.lead_heading[:-1])
    assert np.abs(wrap_angle(seg_heading - mid)).max() < 1e-3


def test_clothoid_transitions_keep_curvature_continuous():
    road = build_road([{"type": "straight", "length_m": 10},
                       {"type": "arc", "radius_m": 30, "angle_deg": 60, "transition_m": 12},
                       {"type": "clothoid", "length_m": 10, "curvature_end_1pm": -0.02},
                       {"type": "clothoid", "length_m": 10, "curvature_end_1pm": 0.0}], RoadStyle())
    dk = np.abs(np.diff(road.lead_kappa))
    assert dk.max() <= (1 / 30) / 12 * SAMPLE_STEP_M + 1e-9  # linear curvature change, never a jump
    total = wrap_angle(road.lead_heading[-1] - road.lead_heading[0])
    assert total == pytest.approx(math.radians(60) - 2 * 0.5 * 10 * 0.02, abs=1e-6)  # clothoids turn L * k / 2


def test_arc_ends_where_geometry_says():
    road = build_road([{"type": "arc", "radius_m": 20, "angle_deg": 90}], RoadStyle(), start_pose=(1.0, 2.0, 0.0))
    assert road.lead_path.xy[-1] == pytest.approx([21.0, 22.0], abs=1e-3)
    assert road.lead_heading[-1] == pytest.approx(math.pi / 2)
    assert road.lead_path.length == pytest.approx(10 * math.pi, abs=1e-3)
    right = build_road([{"type": "arc", "radius_m": 20, "angle_deg": -90}], RoadStyle())
    assert right.lead_path.xy[-1] == pytest.approx([20.0, -20.0], abs=1e-3)


@pytest.mark.parametrize("direction,sign", [("right", -1), ("left", 1)])
def test_right_angle_turn_changes_heading_by_90(direction, sign, material_at):
    road = build_road([{"type": "straight", "length_m": 20},
                       {"type": "intersection", "direction": direction, "approach_m": 10, "exit_m": 10}], RoadStyle())
    assert wrap_angle(road.lead_heading[-1] - road.lead_heading[0]) == pytest.approx(sign * math.pi / 2)
    (j,) = road.junctions
    assert j.kind == "intersection"
    # the lead leaves in the right lane of the crossing road: lane width / 2 right of its axis
    st = road.style
    exit_dir = np.array([math.cos(road.lead_heading[-1]), math.sin(road.lead_heading[-1])])
    rel = road.lead_path.xy[-1] - j.centre_xy
    lateral = exit_dir[0] * rel[1] - exit_dir[1] * rel[0]
    assert lateral == pytest.approx(-st.lead_offset_m, abs=1e-6)
    # the crossing road is drawn: asphalt on both sides of the junction along the crossing direction
    ground = road.ground_layer()
    probes = np.array([j.centre_xy + exit_dir * d for d in (-20.0, 0.0, 20.0)])
    assert np.all(material_at(ground, probes) == int(Material.ASPHALT))


def test_roundabout_goes_counter_clockwise_around_the_island_and_exits(material_at):
    road = build_road([{"type": "straight", "length_m": 20},
                       {"type": "roundabout", "island_radius_m": 8, "exit_deg": 90},
                       {"type": "straight", "length_m": 20}], RoadStyle())
    (j,) = road.junctions
    rel = road.lead_path.xy[road.lead_junction] - j.centre_xy
    ang = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))
    assert np.all(np.diff(ang) > 0)  # always counter-clockwise about the centre
    assert ang[-1] - ang[0] > math.radians(200)  # three quarters round for a left exit
    dist = np.linalg.norm(road.lead_path.xy - j.centre_xy, axis=1)
    assert dist.min() > j.island_radius_m + 1.5  # never on the island
    assert wrap_angle(road.lead_heading[-1] - road.lead_heading[0]) == pytest.approx(math.pi / 2, abs=1e-6)
    assert dist[-1] > j.radius_m  # and it leaves the roundabout
    ground = road.ground_layer()
    assert material_at(ground, j.centre_xy[None])[0] == int(Material.ISLAND)


@pytest.mark.parametrize("exit_deg", [-90.0, 0.0, 180.0])
def test_roundabout_exits(exit_deg):
    road = build_road([{"type": "straight", "length_m": 20}, {"type": "roundabout", "exit_deg": exit_deg}],
                      RoadStyle())
    assert wrap_angle(road.lead_heading[-1] - road.lead_heading[0] - math.radians(exit_deg)) == pytest.approx(0,
                                                                                                              abs=1e-6)


def test_u_turn_reverses_and_legs_are_parallel():
    road = build_road([{"type": "straight", "length_m": 30}, {"type": "u_turn", "radius_m": 9},
                       {"type": "straight", "length_m": 30}], RoadStyle())
    assert abs(wrap_angle(road.lead_heading[-1] - road.lead_heading[0])) == pytest.approx(math.pi, abs=1e-6)
    assert road.lead_path.xy[-1] == pytest.approx([0.0, 18.0], abs=1e-3)


def test_lead_swept_path_is_on_asphalt(mixed, material_at):
    """The lead's body (path +- half its width) drives on asphalt everywhere, junctions included."""
    ground = mixed.ground_layer()
    h = mixed.lead_heading[::5]
    n = np.stack([-np.sin(h), np.cos(h)], 1)
    pts = np.concatenate([mixed.lead_path.xy[::5] + f * 0.95 * n for f in (-1.0, 0.0, 1.0)])
    mats = material_at(ground, pts)
    on_road = np.isin(mats, [int(Material.ASPHALT), int(Material.MARKING_WHITE)])  # zebras are on asphalt
    assert np.all(on_road), np.unique(mats, return_counts=True)


def test_narrow_piece_narrows_around_the_lead(mixed):
    s0, s1 = mixed.piece_ranges[3]
    mid = np.argmin(np.abs(mixed.lead_path.s - 0.5 * (s0 + s1)))
    assert mixed.lead_left_m[mid] == pytest.approx(0.2 + 1.7, abs=1e-6)
    assert mixed.lead_right_m[mid] == pytest.approx(1.7 - 0.2, abs=1e-6)
    before = np.argmin(np.abs(mixed.lead_path.s - (s0 - 1.0)))
    st = mixed.style
    assert mixed.lead_right_m[before] == pytest.approx(st.half_width_m - st.lead_offset_m)


def test_ground_layer_order_and_painted_lines(mixed):
    ground = mixed.ground_layer()
    mats = [int(m) for _, m in ground.polygons]
    first_asphalt = mats.index(int(Material.ASPHALT))
    assert all(m != int(Material.SIDEWALK) for m in mats[first_asphalt:])  # asphalt covers sidewalks
    assert mats.index(int(Material.SIDEWALK)) < mats.index(int(Material.CURB)) < first_asphalt
    dashed = [ln for ln in ground.lines if ln[3] is not None]
    solid = [ln for ln in ground.lines if ln[3] is None]
    assert dashed and solid
    assert all(ln[3] == CENTRE_DASH and ln[2] in (Material.MARKING_WHITE, Material.MARKING_YELLOW) for ln in dashed)
    assert all(0.12 <= ln[1] <= 0.15 for ln in solid)
    # no lane markings inside junctions
    for j in mixed.junctions:
        for pts, *_ in ground.lines:
            assert np.linalg.norm(pts - j.centre_xy, axis=1).min() > j.radius_m - 0.5


def test_roads_without_markings_have_no_lines():
    style = RoadStyle.from_dict({"lanes": 2, "centre_line": "none", "edge_lines": False, "curb": False,
                                 "sidewalk_m": 0, "shoulder_m": 1.0})
    road = build_road(MIXED, style)
    ground = road.ground_layer()
    assert ground.lines == []
    mats = [int(m) for _, m in ground.polygons]
    assert int(Material.DIRT) in mats and int(Material.SIDEWALK) not in mats
    assert mats.count(int(Material.CURB)) == 1  # only the roundabout island's kerb
    top = [m for _, m in ground.polygons if m == Material.MARKING_WHITE]
    assert top == []  # no stop lines or zebras either


def test_two_km_route_is_chunked_and_small():
    pieces = [{"type": "straight", "length_m": 600}, {"type": "arc", "radius_m": 200, "angle_deg": 60},
              {"type": "straight", "length_m": 500}, {"type": "intersection", "direction": "left"},
              {"type": "straight", "length_m": 500}, {"type": "arc", "radius_m": 150, "angle_deg": -40}]
    road = build_road(pieces, RoadStyle())
    assert road.lead_path.length > 1900
    ground = road.ground_layer()
    nbytes = sum(p.nbytes for p, _ in ground.polygons) + sum(q.nbytes for q, *_ in ground.lines)
    assert nbytes < 20e6
    spans = [np.linalg.norm(p.max(0) - p.min(0)) for p, m in ground.polygons if m == Material.ASPHALT]
    assert max(spans) < CHUNK_M + 40  # straight chunks, junction discs and fillets are small too
    assert len(ground.polygons) > 2000 / CHUNK_M


def test_piece_lengths_without_geometry(mixed):
    starts = piece_starts_m(MIXED, RoadStyle())
    assert starts[-1] == pytest.approx(route_length_m(MIXED, RoadStyle()))
    assert starts[-1] == pytest.approx(mixed.lead_path.length, rel=1e-4)
    for (s0, s1), a, b in zip(mixed.piece_ranges, starts[:-1], starts[1:]):
        assert s0 == pytest.approx(a, abs=0.05) and s1 == pytest.approx(b, abs=0.05)


def test_segment_index_distances_match_brute_force():
    rng = np.random.default_rng(3)
    road = build_road(MIXED[:4], RoadStyle())
    index = SegmentIndex(road.lead_path.xy)
    pts = road.lead_path.xy[rng.integers(len(road.lead_path.xy), size=50)] + rng.normal(0, 3, (50, 2))
    a, b = road.lead_path.xy[:-1], road.lead_path.xy[1:]
    ab = b - a
    t = np.clip(((pts[:, None] - a[None]) * ab[None]).sum(-1) / (ab * ab).sum(-1)[None], 0, 1)
    brute = np.linalg.norm(pts[:, None] - (a[None] + t[..., None] * ab[None]), axis=-1).min(1)
    got = index.point_distance(pts, 20.0)
    assert got == pytest.approx(brute, abs=1e-9)
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    polys = np.stack([square * 0.5 + p for p in pts])
    exact = np.array([index.polygon_distance(p, 20.0) for p in polys])
    assert index.convex_distances(polys, 20.0) == pytest.approx(exact, abs=1e-9)


def test_material_raster_agrees_with_polygons(mixed, material_at):
    ground = mixed.ground_layer()
    raster = MaterialRaster(ground, ground_bounds(ground, 5.0), 0.25)
    rng = np.random.default_rng(0)
    lo, hi = np.array(ground_bounds(ground)[:2]), np.array(ground_bounds(ground)[2:])
    pts = lo + rng.random((3000, 2)) * (hi - lo)
    agree = raster.at(pts) == material_at(ground, pts)
    assert agree.mean() > 0.97  # disagreements only within a cell of an edge


BAD = [
    ([{"type": "spiral"}], {}, "'type' must be one of"),
    ([{"type": "straight"}], {}, "'length_m' is required"),
    ([{"type": "straight", "length_m": -5}], {}, "'length_m' must be > 0"),
    ([{"type": "straight", "length_m": 5, "width": 3}], {}, "unknown keys ['width']"),
    ([{"type": "arc", "radius_m": 5, "angle_deg": 90}], {}, "too small for this road"),
    ([{"type": "arc", "radius_m": 20, "angle_deg": 0}], {}, "'angle_deg' must not be 0"),
    ([{"type": "arc", "radius_m": 20, "angle_deg": 10, "transition_m": 30}], {}, "'transition_m' 30 is too long"),
    ([{"type": "arc", "radius_m": "big", "angle_deg": 10}], {}, "'radius_m' must be a finite number"),
    ([{"type": "intersection", "direction": "up"}], {}, "'direction' must be one of"),
    ([{"type": "intersection", "direction": "left", "radius_m": 3}], {}, "radius_m"),
    ([{"type": "roundabout", "exit_deg": -170}], {}, "too close to the entry"),
    ([{"type": "roundabout", "ring_width_m": 2}], {}, "'ring_width_m' must be >="),
    ([{"type": "narrow", "length_m": 30, "width_m": 2.0}], {}, "the lead would not fit"),
    ([{"type": "narrow", "length_m": 30, "width_m": 9.0}], {}, "a narrowing must narrow"),
    ([{"type": "u_turn", "radius_m": 4}], {}, "radius_m"),
    ("straight", {}, "non-empty list"),
    ([{"type": "straight", "length_m": 5}], {"lanes": 3}, "'lanes' must be 1 or 2"),
    ([{"type": "straight", "length_m": 5}], {"lanes": 1, "centre_line": "white"}, "one-lane road"),
    ([{"type": "straight", "length_m": 5}], {"curb": True, "shoulder_m": 1.0}, "'shoulder_m' is for roads"),
    ([{"type": "straight", "length_m": 5}], {"bike_lane_m": 0.5}, "'bike_lane_m' must be 0"),
    ([{"type": "straight", "length_m": 5}], {"lane_width": 3}, "unknown keys ['lane_width']"),
]


@pytest.mark.parametrize("pieces,style,message", BAD)
def test_bad_routes_raise_clear_errors(pieces, style, message):
    with pytest.raises(FisheyeFollowError) as e:
        build_road(pieces, style)
    assert message in str(e.value)
    if isinstance(pieces, list) and not style:
        assert "route[0]" in str(e.value)  # names the piece


def test_parse_route_names_piece_index_and_type():
    with pytest.raises(FisheyeFollowError, match=r"route\[1\] \(arc\): 'radius_m' is required"):
        parse_route([{"type": "straight", "length_m": 5}, {"type": "arc", "angle_deg": 3}], RoadStyle())
