"""Fisheye renderer: casts one ray per pixel through the OCam model into the world.

Because rays come from ``cam2world`` of the real lens model, any field of view works (216 degrees
here, no cube map) and depth and instance ids are exact by construction. Per frame:

1. the camera pose in the world (ego pose x mount x vibration) rotates the precomputed rays;
2. shapes near the camera are culled per 16 x 16 pixel tile by angular bounding discs;
3. the kernel intersects each ray with the ground plane and its tile's candidate shapes and shades
   the nearest hit (ground texture with level of detail, Lambert sun, ambient, headlights at night,
   emissive lights, fog).

Outputs per pixel: RGB (uint8), metric depth along the ray (float32; ``inf`` for sky, 0 outside the
lens), instance id (int32; the lead is :data:`LEAD_INSTANCE_ID`, 0 for ground and sky) and class
(:class:`~fisheye_follow.sim.scene_types.InstanceClass`). Lens effects (rain drops, noise, exposure)
are applied afterwards by :mod:`.lens_effects`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..camera.mount import FisheyeRig, rotation_xyz
from .ground_raster import GroundRaster
from .raycast import cull_tiles, pack_shapes, trace
from .scene_types import InstanceClass, Primitives

#: Instance id of the lead car in every world (the semantic mask is ``instance_id == 1``).
LEAD_INSTANCE_ID = 1
TILE_PX = 16


@dataclass(frozen=True)
class Lighting:
    """Light of one scene. Directions are in the world frame; colours linear RGB."""

    sun_dir: tuple[float, float, float] = (0.45, 0.30, 0.84)
    sun_rgb: tuple[float, float, float] = (0.72, 0.70, 0.66)
    ambient_rgb: tuple[float, float, float] = (0.46, 0.48, 0.54)
    horizon_rgb: tuple[float, float, float] = (0.78, 0.82, 0.88)
    zenith_rgb: tuple[float, float, float] = (0.34, 0.53, 0.84)
    headlights: float = 0.0  # intensity of the ego's headlights
    fog_m: float = 800.0  # distance at which 63 % of the colour is haze (0 = none)
    glow: float = 0.3  # brightness of emissive shapes (lights)
    wet: float = 0.0  # 0 dry .. 1 soaked road (darker ground)

    def pack(self, head_origin=(0.0, 0.0, 0.7), head_dir=(1.0, 0.0)) -> np.ndarray:
        s = np.asarray(self.sun_dir, np.float64)
        s = s / np.linalg.norm(s)
        return np.array([*s, *self.sun_rgb, *self.ambient_rgb, *self.horizon_rgb, *self.zenith_rgb,
                         self.headlights, self.fog_m, self.glow, self.wet, *head_origin, *head_dir], np.float32)


LIGHTING_PRESETS = {
    "day": Lighting(),
    "dusk": Lighting(sun_dir=(0.85, 0.25, 0.12), sun_rgb=(0.70, 0.44, 0.24), ambient_rgb=(0.24, 0.22, 0.27),
                     horizon_rgb=(0.86, 0.55, 0.36), zenith_rgb=(0.20, 0.22, 0.42), headlights=0.5, fog_m=350.0,
                     glow=0.9),
    "night": Lighting(sun_dir=(0.0, 0.0, 1.0), sun_rgb=(0.015, 0.015, 0.02), ambient_rgb=(0.045, 0.045, 0.06),
                      horizon_rgb=(0.05, 0.05, 0.08), zenith_rgb=(0.01, 0.01, 0.025), headlights=1.4, fog_m=0.0,
                      glow=2.5),
    "rain": Lighting(sun_dir=(0.3, 0.2, 0.93), sun_rgb=(0.18, 0.18, 0.19), ambient_rgb=(0.55, 0.57, 0.60),
                     horizon_rgb=(0.62, 0.64, 0.67), zenith_rgb=(0.50, 0.52, 0.56), fog_m=140.0, glow=0.6, wet=1.0),
}


@dataclass
class Frame:
    """One rendered image and its ground truth, all ``(H, W, ...)``."""

    rgb: np.ndarray  # uint8 (H, W, 3)
    depth_m: np.ndarray  # float32 (H, W): along the ray; inf sky; 0 outside the lens
    instance_id: np.ndarray  # int32 (H, W)
    cls: np.ndarray  # uint8 (H, W) InstanceClass
    valid: np.ndarray  # bool (H, W)

    @property
    def lead_mask(self) -> np.ndarray:
        """bool (H, W): pixels that see the lead car."""
        return self.instance_id == LEAD_INSTANCE_ID


def camera_pose_world(ego_xy_yaw, rig: FisheyeRig, jitter_rad=(0.0, 0.0, 0.0)):
    """World-from-camera rotation (3, 3) and camera centre (3,) for an ego pose (x, y, yaw).

    ``jitter_rad`` = (roll, pitch, yaw) added to the mount (camera vibration).
    """
    x, y, yaw = ego_xy_yaw
    mount = rig.mount.perturbed(*jitter_rad)
    r_wv = rotation_xyz(0.0, 0.0, yaw)
    rot = r_wv @ mount.rotation_vehicle_from_camera
    origin = r_wv @ mount.position_vehicle_m + np.array([x, y, 0.0])
    return rot, origin


class FisheyeRenderer:
    """Renders frames of one world through one rig (at the rig's camera resolution)."""

    def __init__(self, rig: FisheyeRig, ground: GroundRaster, max_distance_m: float = 120.0):
        self.rig = rig
        self.ground = ground
        self.max_distance_m = float(max_distance_m)
        cam = rig.camera
        self.height, self.width = cam.height, cam.width
        uu, vv = np.meshgrid(np.arange(self.width, dtype=np.float64), np.arange(self.height, dtype=np.float64))
        rays, valid = cam.cam2world(np.stack([uu, vv], -1))
        self.valid = valid
        tiles_x = (self.width + TILE_PX - 1) // TILE_PX
        tile_of_pixel = (vv // TILE_PX).astype(np.int64) * tiles_x + (uu // TILE_PX).astype(np.int64)
        flat_valid = np.nonzero(valid.ravel())[0]
        tile_ids = tile_of_pixel.ravel()[flat_valid]
        order = np.argsort(tile_ids, kind="stable")  # pixels of one tile together: better locality
        self.pixel_index = flat_valid[order]
        used_tiles, pix_tile = np.unique(tile_ids[order], return_inverse=True)
        self.pix_tile = pix_tile.astype(np.int32)
        self.rays_cam = rays.reshape(-1, 3)[self.pixel_index].astype(np.float32)
        n_t = len(used_tiles)
        sums = np.zeros((n_t, 3))
        np.add.at(sums, self.pix_tile, self.rays_cam)
        tile_dir = sums / np.linalg.norm(sums, axis=1, keepdims=True)
        cosang = np.einsum("pk,pk->p", self.rays_cam, tile_dir[self.pix_tile])
        half = np.zeros(n_t)
        np.maximum.at(half, self.pix_tile, np.arccos(np.clip(cosang, -1, 1)))
        self.pixel_angle = math.radians(cam.fov_deg()["horizontal"]) / self.width
        self.tile_dir_cam = tile_dir.astype(np.float32)
        self.tile_half = (half + 1.5 * self.pixel_angle).astype(np.float32)

    def render(self, ego_pose, shapes: Primitives, lighting: Lighting = LIGHTING_PRESETS["day"],
               jitter_rad=(0.0, 0.0, 0.0)) -> Frame:
        """Render what the camera on an ego at ``ego_pose = (x, y, yaw)`` sees of ``shapes``.

        ``shapes`` should already exclude the ego car itself.
        """
        rot, origin = camera_pose_world(ego_pose, self.rig, jitter_rad)
        near = shapes.select_near(origin[:2], self.max_distance_m)
        packed = pack_shapes(near)
        rot32 = rot.astype(np.float32)
        origin32 = origin.astype(np.float32)
        tile_dir_w = (self.tile_dir_cam @ rot32.T).astype(np.float32)
        offsets, indices = cull_tiles(tile_dir_w, self.tile_half, origin32, packed["centre"], packed["radius"],
                                      np.float32(self.max_distance_m))
        win = self.ground.window(origin[:2])
        x, y, yaw = ego_pose
        front = self.rig.mount.x_m
        head_origin = (x + front * math.cos(yaw), y + front * math.sin(yaw), 0.7)
        light = lighting.pack(head_origin, (math.cos(yaw), math.sin(yaw)))
        rgb, depth, iid, cls = trace(
            self.pix_tile, self.rays_cam, rot32, origin32, offsets, indices, packed["kind"], packed["centre"],
            packed["half"], packed["cossin"], packed["colour"], packed["emission"], packed["iid"], packed["cls"],
            win.atlases[0], win.atlases[1], win.atlases[2], win.slot_grid,
            np.asarray(win.origin_xy, np.float32), np.float32(win.tile_m), np.asarray(win.level_res_m, np.float32),
            light, np.float32(self.pixel_angle))
        h, w = self.height, self.width
        img = np.zeros((h * w, 3), np.float32)
        img[self.pixel_index] = rgb
        dep = np.zeros(h * w, np.float32)
        dep[self.pixel_index] = depth
        ids = np.zeros(h * w, np.int32)
        ids[self.pixel_index] = iid
        cl = np.full(h * w, int(InstanceClass.INVALID), np.uint8)
        cl[self.pixel_index] = cls.astype(np.uint8)
        return Frame(rgb=np.clip(img * 255.0 + 0.5, 0, 255).astype(np.uint8).reshape(h, w, 3),
                     depth_m=dep.reshape(h, w), instance_id=ids.reshape(h, w), cls=cl.reshape(h, w),
                     valid=self.valid.copy())
