"""The renderer against the camera model: where shapes land, their depth, the lead mask."""

import math

import numpy as np
import pytest

from fisheye_follow.camera import default_rig
from fisheye_follow.sim.ground_raster import GroundRaster
from fisheye_follow.sim.lens_effects import LensEffects, SensorConditions
from fisheye_follow.sim.renderer import LEAD_INSTANCE_ID, LIGHTING_PRESETS, FisheyeRenderer, camera_pose_world
from fisheye_follow.sim.scene_types import GroundLayer, InstanceClass, Material, Primitives
from fisheye_follow.sim.vehicle_shapes import CarStyle, car_primitives
from fisheye_follow.protocol import LEAD_CAR

W, H = 320, 180


@pytest.fixture(scope="module")
def renderer():
    rig = default_rig().resized(W, H)
    g = GroundLayer()
    g.polygons.append((np.array([[-50, -3.5], [200, -3.5], [200, 3.5], [-50, 3.5]]), Material.ASPHALT))
    g.lines.append((np.array([[-50, 0], [200, 0]]), 0.12, Material.MARKING_WHITE, (3, 6)))
    return FisheyeRenderer(rig, GroundRaster(g, seed=0))


def test_box_lands_at_projected_pixels_with_the_right_depth(renderer):
    rig = renderer.rig
    ego = (2.0, -1.0, math.radians(20))
    rot, origin = camera_pose_world(ego, rig)
    # a box 7 m in front of the camera, facing it
    fwd = rot[:, 2].copy()
    fwd[2] = 0
    fwd /= np.linalg.norm(fwd)
    centre = origin + 7.0 * fwd
    centre[2] = 1.0
    yaw = math.atan2(fwd[1], fwd[0])
    box = Primitives.box(centre, (0.5, 1.0, 0.6), yaw, (0.8, 0.2, 0.2), 5, InstanceClass.STATIC)
    f = renderer.render(ego, box)
    hit = f.instance_id == 5
    assert hit.sum() > 100
    # every pixel that sees the box has a ray that hits the box at the reported depth
    vv, uu = np.nonzero(hit)
    rays, ok = rig.camera.cam2world(np.stack([uu, vv], -1).astype(np.float64))
    pts = origin + (rays @ rot.T) * f.depth_m[vv, uu][:, None]
    c, s = math.cos(yaw), math.sin(yaw)
    local = pts - centre
    lx, ly = c * local[:, 0] + s * local[:, 1], -s * local[:, 0] + c * local[:, 1]
    tol = 2e-3
    assert (np.abs(lx) <= 0.5 + tol).all() and (np.abs(ly) <= 1.0 + tol).all() and (np.abs(local[:, 2]) <= 0.6 + tol).all()
    on_face = np.isclose(np.abs(lx), 0.5, atol=tol) | np.isclose(np.abs(ly), 1.0, atol=tol) | np.isclose(np.abs(local[:, 2]), 0.6, atol=tol)
    assert on_face.all()
    # the box's front face centre projects inside the hit region, with the projected depth
    face = centre - 0.5 * np.array([c, s, 0.0])
    uv, ok = rig.project_vehicle_points(_world_to_vehicle(face, ego))
    assert ok.all()
    u, v = np.round(uv[0]).astype(int)
    assert hit[v, u]
    assert abs(f.depth_m[v, u] - np.linalg.norm(face - origin)) < 0.05


def _world_to_vehicle(p, ego):
    x, y, yaw = ego
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = p[0] - x, p[1] - y
    return np.array([[c * dx + s * dy, -s * dx + c * dy, p[2]]])


def test_ground_depth_matches_plane_intersection(renderer):
    f = renderer.render((0.0, 0.0, 0.0), Primitives())
    ground = f.cls == InstanceClass.GROUND
    assert ground.mean() > 0.2
    assert np.isinf(f.depth_m[f.cls == InstanceClass.SKY]).all()
    assert (f.depth_m[~f.valid] == 0).all() and (f.rgb[~f.valid] == 0).all()
    rot, origin = camera_pose_world((0.0, 0.0, 0.0), renderer.rig)
    vv, uu = np.nonzero(ground)
    rays, _ = renderer.rig.camera.cam2world(np.stack([uu, vv], -1).astype(np.float64))
    expected = -origin[2] / (rays @ rot.T)[:, 2]
    near = expected < 500.0  # at grazing angles float32 rays cannot resolve km-scale distances
    assert near.mean() > 0.95
    np.testing.assert_allclose(f.depth_m[vv, uu][near], expected[near], rtol=1e-3)


def test_lead_mask_matches_projected_silhouette(renderer):
    rig = renderer.rig
    lead = car_primitives(9.0, 0.0, 0.0, CarStyle.from_size(LEAD_CAR), LEAD_INSTANCE_ID, InstanceClass.LEAD)
    f = renderer.render((0.0, 0.0, 0.0), lead)
    mask = f.lead_mask
    assert mask.sum() > 200
    assert (f.cls[mask] == InstanceClass.LEAD).all()
    # silhouette: project a dense sampling of the car's box surfaces (visible or not, the car is
    # convex enough from behind that its outline is its boxes' outline)
    rng = np.random.default_rng(0)
    pts = []
    for c, h, yaw in zip(lead.box_centre, lead.box_half, lead.box_yaw):
        q = rng.uniform(-1, 1, size=(4000, 3)) * h
        cs, sn = math.cos(yaw), math.sin(yaw)
        pts.append(np.stack([c[0] + cs * q[:, 0] - sn * q[:, 1], c[1] + sn * q[:, 0] + cs * q[:, 1], c[2] + q[:, 2]], 1))
    uv, ok = rig.project_vehicle_points(np.concatenate(pts))
    sil = np.zeros_like(mask)
    ij = np.round(uv[ok]).astype(int)
    sil[ij[:, 1].clip(0, H - 1), ij[:, 0].clip(0, W - 1)] = True
    iou = (sil & mask).sum() / (sil | mask).sum()
    assert iou > 0.85, iou


def test_occlusion_nearest_shape_wins(renderer):
    near = Primitives.box((6.0, 0.0, 1.0), (0.2, 0.5, 0.5), 0.0, (1, 1, 1), 7, InstanceClass.STATIC)
    far = Primitives.box((9.0, 0.0, 1.0), (0.2, 3.0, 2.0), 0.0, (1, 0, 0), 8, InstanceClass.STATIC)
    f = renderer.render((0.0, 0.0, 0.0), Primitives.concat([near, far]))
    assert (f.instance_id == 7).sum() > 20 and (f.instance_id == 8).sum() > (f.instance_id == 7).sum()
    assert f.depth_m[f.instance_id == 7].max() < f.depth_m[f.instance_id == 8].min()


def test_rendering_is_deterministic_and_conditions_differ(renderer):
    lead = car_primitives(9.0, 0.0, 0.0, CarStyle.from_size(LEAD_CAR), LEAD_INSTANCE_ID, InstanceClass.LEAD,
                          lights_on=True)
    a = renderer.render((0.0, 0.0, 0.0), lead, LIGHTING_PRESETS["day"])
    b = renderer.render((0.0, 0.0, 0.0), lead, LIGHTING_PRESETS["day"])
    assert (a.rgb == b.rgb).all() and (a.depth_m == b.depth_m).all()
    n = renderer.render((0.0, 0.0, 0.0), lead, LIGHTING_PRESETS["night"])
    assert n.rgb[n.valid].mean() < 0.4 * a.rgb[a.valid].mean()
    # at night the glowing tail lights are the brightest red of the lead
    red = n.rgb[n.lead_mask][:, 0].astype(int)
    assert red.max() > 200


def test_lens_effects_are_seeded_and_rain_adds_drops(renderer):
    f = renderer.render((0.0, 0.0, 0.0), Primitives())
    dry = LensEffects(W, H, f.valid, SensorConditions(rain=0.0), seed=3)
    wet1 = LensEffects(W, H, f.valid, SensorConditions(rain=1.0), seed=3)
    wet2 = LensEffects(W, H, f.valid, SensorConditions(rain=1.0), seed=3)
    a, b = wet1.apply(f.rgb), wet2.apply(f.rgb)
    assert (a == b).all()
    assert len(wet1.drops) > 5 and not dry.drops
    d = dry.apply(f.rgb)
    assert (d[~f.valid] == 0).all()
    assert 0.5 < np.abs(d.astype(int) - f.rgb).mean() < 20


def test_ground_raster_memory_is_bounded_on_a_long_drive():
    g = GroundLayer()
    g.polygons.append((np.array([[0, -3.5], [3000, -3.5], [3000, 3.5], [0, 3.5]]), Material.ASPHALT))
    raster = GroundRaster(g, seed=1, window_tiles=5)
    before = raster.nbytes
    for x in np.arange(0, 2500, 40.0):
        win = raster.window((x, 0.0))
        assert (win.slot_grid >= 0).all()
    assert raster.nbytes == before < 2 * 1024**3
    # the tile under the road is asphalt-grey, the one beside it grass-green
    win = raster.window((100.0, 0.0))
    tile_road = win.atlases[0][win.slot_grid[2, 2]]
    assert abs(int(tile_road[..., 0].mean()) - int(tile_road[..., 1].mean())) < 30
