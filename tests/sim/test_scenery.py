"""Static props: placement rules, narrow obstacles, determinism."""

import math

import numpy as np
import pytest

from fisheye_follow.errors import FisheyeFollowError
from fisheye_follow.sim.collision import polygons_overlap
from fisheye_follow.sim.road import RoadStyle, build_road
from fisheye_follow.sim.scene_types import InstanceClass, Material
from fisheye_follow.sim.scenery import LEAD_CLEARANCE_M, LEAD_HALF_WIDTH_M, NarrowObstacles, place_scenery

PIECES = [
    {"type": "straight", "length_m": 60},
    {"type": "arc", "radius_m": 30, "angle_deg": 70, "transition_m": 8},
    {"type": "narrow", "length_m": 40, "width_m": 3.4, "offset_m": 0.25, "taper_m": 6},
    {"type": "intersection", "direction": "right", "approach_m": 25, "exit_m": 25},
    {"type": "roundabout", "exit_deg": 0, "approach_m": 25, "exit_m": 25},
    {"type": "straight", "length_m": 60},
]


@pytest.fixture(scope="module")
def road():
    return build_road(PIECES, RoadStyle.from_dict({"sidewalk_m": 2.5, "verge_m": 1.0}))


@pytest.fixture(scope="module")
def narrow_spec(road):
    s0, s1 = road.piece_ranges[2]
    return NarrowObstacles(start_m=s0 + 7.0, end_m=s1 - 7.0, side="right", clearance_m=0.2)


@pytest.fixture(scope="module")
def scenery(road, narrow_spec):
    return place_scenery(road, np.random.default_rng(7), density=1.5, first_id=2, narrow=narrow_spec)


def _densify(poly, step=0.05):
    """Points along a polygon's edges every ``step`` metres, plus its centroid."""
    out = [poly.mean(0)[None]]
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        out.append(a + np.linspace(0, 1, n, endpoint=False)[:, None] * (b - a))
    return np.concatenate(out)


def _dist_to_path(points, path_xy, far_m=4.0):
    """Brute-force distance from points to a polyline (m); points surely farther than ``far_m`` get inf."""
    coarse = path_xy[::10]  # vertices 2 m apart: every path point is within 1 m of one
    d_coarse = np.array([np.linalg.norm(coarse - p, axis=1).min() for p in points])
    out = np.full(len(points), np.inf)
    near = np.nonzero(d_coarse < far_m + 1.0)[0]
    a, b = path_xy[:-1], path_xy[1:]
    ab = b - a
    for chunk in np.array_split(near, max(1, len(near) // 200)):
        if len(chunk) == 0:
            continue
        q = points[chunk]
        t = np.clip(((q[:, None] - a[None]) * ab[None]).sum(-1) / (ab * ab).sum(-1)[None], 0, 1)
        out[chunk] = np.linalg.norm(q[:, None] - (a[None] + t[..., None] * ab[None]), axis=-1).min(1)
    return out


def _outlines(prims, low_only=True):
    """Horizontal outlines of all shapes (that reach below 4.5 m when ``low_only``), with their ids."""
    out = []
    for c, h, yaw, i in zip(prims.box_centre, prims.box_half, prims.box_yaw, prims.box_id):
        if low_only and c[2] - h[2] > 4.5:
            continue
        cs, sn = math.cos(yaw), math.sin(yaw)
        loc = np.array([[-h[0], -h[1]], [h[0], -h[1]], [h[0], h[1]], [-h[0], h[1]]])
        out.append((c[:2] + loc @ np.array([[cs, sn], [-sn, cs]]), i))
    a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    ring = np.stack([np.cos(a), np.sin(a)], 1)
    for b, r, i in zip(prims.cyl_base, prims.cyl_radius, prims.cyl_id):
        if not (low_only and b[2] > 4.5):
            out.append((b[:2] + r * ring, i))
    for c, r, i in zip(prims.ell_centre, prims.ell_radii, prims.ell_id):
        if not (low_only and c[2] - r[2] > 4.5):
            out.append((c[:2] + r[:2] * ring, i))
    return out


def test_props_are_off_the_road(road, scenery, material_at):
    ground = road.ground_layer()
    for poly, kind in zip(scenery.footprints, scenery.kinds):
        if kind.startswith("narrow_"):
            continue
        mats = set(material_at(ground, _densify(poly)).tolist())
        assert not mats & {int(Material.ASPHALT), int(Material.CURB), int(Material.DIRT)}, (kind, mats)
        if kind not in ("lamp", "pole", "sign"):
            assert int(Material.SIDEWALK) not in mats, kind
        if int(Material.ISLAND) in mats:
            assert kind in ("tree", "bush")


def test_props_keep_clear_of_the_lead_swept_path(road, scenery):
    narrow_ids = {i for i, k in zip(scenery.ids, scenery.kinds) if k.startswith("narrow_")}
    need = LEAD_HALF_WIDTH_M + LEAD_CLEARANCE_M
    pts = [_densify(outline, 0.1) for outline, i in _outlines(scenery.primitives) if int(i) not in narrow_ids]
    d = _dist_to_path(np.concatenate(pts), road.lead_path.xy)
    assert d.min() >= need - 0.05, d.min()


def test_narrow_obstacles_are_exactly_at_the_clearance(road, scenery, narrow_spec):
    polys = [p for p, k in zip(scenery.footprints, scenery.kinds) if k.startswith("narrow_")]
    assert len(polys) >= 8
    kinds = {k for k in scenery.kinds if k.startswith("narrow_")}
    assert kinds <= {"narrow_car", "narrow_barrier", "narrow_cone"} and len(kinds) >= 2
    target = LEAD_HALF_WIDTH_M + 0.2
    for p in polys:
        d = _dist_to_path(_densify(p, 0.01), road.lead_path.xy).min()
        assert d == pytest.approx(target, abs=0.01)
        s, lat = road.lead_path.project(p.mean(0))
        assert lat < 0 and narrow_spec.start_m - 0.1 <= s <= narrow_spec.end_m + 0.1  # on the right, in range
    # and they leave the lead its 20 cm on that side, with more on the other
    assert road.lead_left_m[np.argmin(np.abs(road.lead_path.s - narrow_spec.start_m - 5))] > target


def test_props_do_not_overlap_each_other(scenery):
    fps, ids = scenery.footprints, scenery.ids
    centres = np.array([p.mean(0) for p in fps])
    radii = np.array([np.linalg.norm(p - p.mean(0), axis=1).max() for p in fps])
    close = np.linalg.norm(centres[:, None] - centres[None], axis=-1) < radii[:, None] + radii[None]
    for a, b in zip(*np.nonzero(np.triu(close, 1))):
        if ids[a] != ids[b]:
            assert not polygons_overlap(fps[a], fps[b], 1e-6), (scenery.kinds[a], scenery.kinds[b])


def test_ids_classes_and_footprints(scenery):
    pr = scenery.primitives
    all_ids = np.concatenate([pr.box_id, pr.cyl_id, pr.ell_id])
    assert all_ids.min() >= 2 and all_ids.max() < scenery.next_id
    assert set(all_ids.tolist()) == set(scenery.ids)
    classes = np.concatenate([pr.box_class, pr.cyl_class, pr.ell_class])
    assert np.all(classes == int(InstanceClass.STATIC))
    assert (pr.ell_emission == 1.0).any()  # lamp heads glow at night
    for p in scenery.footprints:  # convex, counter-clockwise
        e = np.roll(p, -1, axis=0) - p
        cross = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
        assert np.all(cross >= -1e-9)
    kinds = set(scenery.kinds)
    for k in ("lamp", "tree", "bush", "building", "parked_car", "sign"):
        assert k in kinds, k


def test_same_seed_same_props_and_density_scales(road):
    a = place_scenery(road, np.random.default_rng(11), 1.0)
    b = place_scenery(road, np.random.default_rng(11), 1.0)
    c = place_scenery(road, np.random.default_rng(12), 1.0)
    for name in a.primitives.__dataclass_fields__:
        assert np.array_equal(getattr(a.primitives, name), getattr(b.primitives, name))
    assert a.kinds == b.kinds and all(np.array_equal(p, q) for p, q in zip(a.footprints, b.footprints))
    assert not np.array_equal(a.primitives.cyl_base, c.primitives.cyl_base)
    sparse = place_scenery(road, np.random.default_rng(11), 0.3)
    dense = place_scenery(road, np.random.default_rng(11), 2.0)
    assert len(dense.footprints) > 2 * len(sparse.footprints)
    assert len(place_scenery(road, np.random.default_rng(11), 0.0).footprints) == 0


@pytest.mark.parametrize("d,message", [
    ({"start_m": 10}, "'end_m' is required"),
    ({"start_m": 30, "end_m": 10}, "start_m < end_m"),
    ({"start_m": 0, "end_m": 10, "side": "middle"}, "'side' must be"),
    ({"start_m": 0, "end_m": 10, "clearance_m": -1}, "'clearance_m' must be in"),
    ({"start_m": 0, "end_m": 10, "kinds": ["tank"]}, "'kinds' must be"),
    ({"start_m": 0, "end_m": 10, "colour": "red"}, "unknown keys ['colour']"),
])
def test_bad_narrow_obstacles(d, message):
    with pytest.raises(FisheyeFollowError) as e:
        NarrowObstacles.from_dict(d)
    assert message in str(e.value)


def test_bad_density_and_range(road):
    with pytest.raises(FisheyeFollowError, match="density"):
        place_scenery(road, np.random.default_rng(0), 5.0)
    with pytest.raises(FisheyeFollowError, match="beyond the route's end"):
        place_scenery(road, np.random.default_rng(0), 1.0, narrow=NarrowObstacles(0.0, 1e5))
