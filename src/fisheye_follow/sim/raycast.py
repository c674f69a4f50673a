"""Numba kernels of the ray caster: tile culling, ray/shape intersection, shading.

Shapes are packed into flat arrays (see :func:`pack_shapes`); shape type 0 is an oriented box (yaw
only), 1 a vertical cylinder, 2 an axis-aligned ellipsoid. The ground is the plane z = 0, textured
from :class:`~fisheye_follow.sim.ground_raster.GroundWindow` atlases. Everything is float32.
"""

from __future__ import annotations

import math
import os

# numba's OpenMP layer leaves its worker threads spinning after a parallel render, and every later
# PyTorch call in the same process then costs 40-100x the CPU time (measured); the workqueue layer
# does not. An explicit NUMBA_THREADING_LAYER in the environment still wins.
os.environ.setdefault("NUMBA_THREADING_LAYER", "workqueue")

import numba as nb  # noqa: E402
import numpy as np

from .scene_types import InstanceClass, Primitives

BOX, CYLINDER, ELLIPSOID = 0, 1, 2
SKY_DEPTH = np.float32(np.inf)
_EPS = np.float32(1e-4)


def pack_shapes(p: Primitives) -> dict[str, np.ndarray]:
    """Flatten boxes, cylinders and ellipsoids into one set of arrays for the kernels.

    Returns arrays ``kind (N,) int8``, ``centre (N, 3)``, ``half (N, 3)`` (box half extents,
    cylinder (r, r, h/2), ellipsoid radii), ``cossin (N, 2)`` of the yaw, ``radius (N,)`` of the
    bounding sphere, ``colour (N, 3)``, ``emission (N,)``, ``iid (N,) int32``, ``cls (N,) int8``.
    """
    nb_, nc, ne = p.counts
    cyl_centre = p.cyl_base + np.stack([np.zeros(nc), np.zeros(nc), 0.5 * p.cyl_height], 1).astype(np.float32)
    cyl_half = np.stack([p.cyl_radius, p.cyl_radius, 0.5 * p.cyl_height], 1).astype(np.float32).reshape(nc, 3)
    kind = np.concatenate([np.full(nb_, BOX), np.full(nc, CYLINDER), np.full(ne, ELLIPSOID)]).astype(np.int8)
    centre = np.concatenate([p.box_centre, cyl_centre.reshape(nc, 3), p.ell_centre]).astype(np.float32)
    half = np.concatenate([p.box_half, cyl_half, p.ell_radii]).astype(np.float32)
    yaw = np.concatenate([p.box_yaw, np.zeros(nc + ne, np.float32)])
    cossin = np.stack([np.cos(yaw), np.sin(yaw)], 1).astype(np.float32)
    return {
        "kind": kind, "centre": centre.reshape(-1, 3), "half": half.reshape(-1, 3), "cossin": cossin.reshape(-1, 2),
        "radius": np.linalg.norm(half.reshape(-1, 3), axis=1).astype(np.float32),
        "colour": np.concatenate([p.box_colour, p.cyl_colour, p.ell_colour]).astype(np.float32).reshape(-1, 3),
        "emission": np.concatenate([p.box_emission, p.cyl_emission, p.ell_emission]).astype(np.float32),
        "iid": np.concatenate([p.box_id, p.cyl_id, p.ell_id]).astype(np.int32),
        "cls": np.concatenate([p.box_class, p.cyl_class, p.ell_class]).astype(np.int8),
    }


@nb.njit(cache=True, parallel=True, fastmath=True)
def cull_tiles(tile_dir_w, tile_half_angle, origin, centre, radius, max_dist):
    """Candidate shapes per screen tile (CSR): a shape is a candidate of a tile if its bounding
    sphere's angular disc overlaps the tile's cone of rays (all in world orientation).

    Returns ``(offsets (T + 1,), indices (M,))``.
    """
    n_tiles = tile_dir_w.shape[0]
    n = centre.shape[0]
    dirs = np.zeros((n, 3), np.float32)
    ang = np.zeros(n, np.float32)
    use = np.zeros(n, np.bool_)
    for k in range(n):
        dx = centre[k, 0] - origin[0]
        dy = centre[k, 1] - origin[1]
        dz = centre[k, 2] - origin[2]
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        if d - radius[k] > max_dist:
            continue
        use[k] = True
        if d <= radius[k] * 1.0001:
            ang[k] = 10.0  # camera inside the bounding sphere: candidate everywhere
            dirs[k, 0] = 1.0
        else:
            dirs[k, 0] = dx / d
            dirs[k, 1] = dy / d
            dirs[k, 2] = dz / d
            ang[k] = math.asin(min(1.0, radius[k] / d))
    counts = np.zeros(n_tiles, np.int64)
    mark = np.zeros((n_tiles, n), np.bool_)
    for t in nb.prange(n_tiles):
        c = 0
        for k in range(n):
            if not use[k]:
                continue
            if ang[k] >= 3.0:
                mark[t, k] = True
                c += 1
                continue
            cosang = tile_dir_w[t, 0] * dirs[k, 0] + tile_dir_w[t, 1] * dirs[k, 1] + tile_dir_w[t, 2] * dirs[k, 2]
            lim = tile_half_angle[t] + ang[k]
            if lim >= math.pi or cosang >= math.cos(lim):
                mark[t, k] = True
                c += 1
        counts[t] = c
    offsets = np.zeros(n_tiles + 1, np.int64)
    for t in range(n_tiles):
        offsets[t + 1] = offsets[t] + counts[t]
    indices = np.zeros(offsets[-1], np.int32)
    for t in nb.prange(n_tiles):
        j = offsets[t]
        for k in range(n):
            if mark[t, k]:
                indices[j] = k
                j += 1
    return offsets, indices


@nb.njit(inline="always", fastmath=True)
def _hit_box(ox, oy, oz, dx, dy, dz, cx, cy, cz, hx, hy, hz, c, s):
    # into the box frame (rotation by -yaw about z)
    rx, ry, rz = ox - cx, oy - cy, oz - cz
    lx = c * rx + s * ry
    ly = -s * rx + c * ry
    lz = rz
    ldx = c * dx + s * dy
    ldy = -s * dx + c * dy
    ldz = dz
    tmin = -1e30
    tmax = 1e30
    axis = 0
    sign = 1.0
    for a in range(3):
        if a == 0:
            o, d, h = lx, ldx, hx
        elif a == 1:
            o, d, h = ly, ldy, hy
        else:
            o, d, h = lz, ldz, hz
        if abs(d) < 1e-12:
            if o < -h or o > h:
                return -1.0, 0.0, 0.0, 0.0
            continue
        inv = 1.0 / d
        t1 = (-h - o) * inv
        t2 = (h - o) * inv
        if t1 > t2:
            t1, t2 = t2, t1
        if t1 > tmin:
            tmin = t1
            axis = a
            sign = -1.0 if d > 0 else 1.0
        if t2 < tmax:
            tmax = t2
        if tmin > tmax:
            return -1.0, 0.0, 0.0, 0.0
    if tmin <= _EPS:
        return -1.0, 0.0, 0.0, 0.0  # behind, or the camera is inside
    if axis == 0:
        nx, ny, nz = sign * c, sign * s, 0.0
    elif axis == 1:
        nx, ny, nz = -sign * s, sign * c, 0.0
    else:
        nx, ny, nz = 0.0, 0.0, sign
    return tmin, nx, ny, nz


@nb.njit(inline="always", fastmath=True)
def _hit_cylinder(ox, oy, oz, dx, dy, dz, cx, cy, cz, r, hz):
    z0, z1 = cz - hz, cz + hz
    best = 1e30
    nx = ny = nz = 0.0
    fx, fy = ox - cx, oy - cy
    a = dx * dx + dy * dy
    if a > 1e-12:
        b = fx * dx + fy * dy
        cc = fx * fx + fy * fy - r * r
        disc = b * b - a * cc
        if disc >= 0.0:
            t = (-b - math.sqrt(disc)) / a
            if t > _EPS:
                z = oz + t * dz
                if z0 <= z <= z1:
                    best = t
                    nx, ny, nz = (fx + t * dx) / r, (fy + t * dy) / r, 0.0
    if abs(dz) > 1e-12:
        for zc, sgn in ((z1, 1.0), (z0, -1.0)):
            t = (zc - oz) / dz
            if _EPS < t < best:
                px, py = fx + t * dx, fy + t * dy
                if px * px + py * py <= r * r:
                    best = t
                    nx, ny, nz = 0.0, 0.0, sgn
    if best >= 1e29:
        return -1.0, 0.0, 0.0, 0.0
    return best, nx, ny, nz


@nb.njit(inline="always", fastmath=True)
def _hit_ellipsoid(ox, oy, oz, dx, dy, dz, cx, cy, cz, ax, ay, az):
    px, py, pz = (ox - cx) / ax, (oy - cy) / ay, (oz - cz) / az
    qx, qy, qz = dx / ax, dy / ay, dz / az
    a = qx * qx + qy * qy + qz * qz
    b = px * qx + py * qy + pz * qz
    c = px * px + py * py + pz * pz - 1.0
    disc = b * b - a * c
    if disc < 0.0:
        return -1.0, 0.0, 0.0, 0.0
    t = (-b - math.sqrt(disc)) / a
    if t <= _EPS:
        return -1.0, 0.0, 0.0, 0.0
    hx, hy, hz = (px + t * qx) / ax, (py + t * qy) / ay, (pz + t * qz) / az
    n = math.sqrt(hx * hx + hy * hy + hz * hz)
    return t, hx / n, hy / n, hz / n


@nb.njit(inline="always", fastmath=True)
def _sample_level(atlas, slot, fx, fy):
    """Bilinear sample of atlas[slot] at texel coordinates (fx, fy) (texel centres at k + 0.5)."""
    n = atlas.shape[1]
    x = fx - 0.5
    y = fy - 0.5
    x0 = int(math.floor(x))
    y0 = int(math.floor(y))
    wx = x - x0
    wy = y - y0
    x0c = min(max(x0, 0), n - 1)
    x1c = min(max(x0 + 1, 0), n - 1)
    y0c = min(max(y0, 0), n - 1)
    y1c = min(max(y0 + 1, 0), n - 1)
    r = g = b = 0.0
    for (yy, xx, w) in ((y0c, x0c, (1 - wx) * (1 - wy)), (y0c, x1c, wx * (1 - wy)),
                        (y1c, x0c, (1 - wx) * wy), (y1c, x1c, wx * wy)):
        r += w * atlas[slot, yy, xx, 0]
        g += w * atlas[slot, yy, xx, 1]
        b += w * atlas[slot, yy, xx, 2]
    return r / 255.0, g / 255.0, b / 255.0


@nb.njit(cache=True, parallel=True, fastmath=True)
def trace(pix_tile, rays_cam, rot, origin, offsets, indices, kind, centre, half, cossin, colour, emission,
          iid, cls, atlas0, atlas1, atlas2, slot_grid, win_origin, tile_m, res, light, pixel_angle):
    """Trace one ray per valid pixel.

    Args:
        pix_tile: ``(P,)`` tile index of each valid pixel.
        rays_cam: ``(P, 3)`` unit rays in the camera frame.
        rot: ``(3, 3)`` world-from-camera rotation; origin ``(3,)`` camera centre in the world.
        offsets, indices: candidate shapes per tile (from :func:`cull_tiles`).
        light: ``(24,)`` lighting parameters (see ``renderer.Lighting.pack``).
        pixel_angle: angular size of one pixel (rad), for the ground texture's level of detail.
    Returns:
        ``rgb (P, 3) float32`` in [0, ~1], ``depth (P,)`` metres along the ray (inf for sky),
        ``iid (P,) int32`` and ``cls (P,) int8``.
    """
    n = rays_cam.shape[0]
    out_rgb = np.zeros((n, 3), np.float32)
    out_depth = np.zeros(n, np.float32)
    out_iid = np.zeros(n, np.int32)
    out_cls = np.zeros(n, np.int8)
    sun_x, sun_y, sun_z = light[0], light[1], light[2]
    sun_r, sun_g, sun_b = light[3], light[4], light[5]
    amb_r, amb_g, amb_b = light[6], light[7], light[8]
    hor_r, hor_g, hor_b = light[9], light[10], light[11]
    zen_r, zen_g, zen_b = light[12], light[13], light[14]
    head_on = light[15]
    fog_dist = light[16]
    glow = light[17]
    wet = light[18]
    hx_, hy_, hz_ = light[19], light[20], light[21]  # headlight origin (world)
    hdx, hdy = light[22], light[23]  # headlight direction (world, horizontal)
    g_size = slot_grid.shape[0]
    for p in nb.prange(n):
        rx, ry, rz = rays_cam[p, 0], rays_cam[p, 1], rays_cam[p, 2]
        dx = rot[0, 0] * rx + rot[0, 1] * ry + rot[0, 2] * rz
        dy = rot[1, 0] * rx + rot[1, 1] * ry + rot[1, 2] * rz
        dz = rot[2, 0] * rx + rot[2, 1] * ry + rot[2, 2] * rz
        ox, oy, oz = origin[0], origin[1], origin[2]
        best = 1e30
        hit = -2  # -2 sky, -1 ground, k shape
        nx = ny = nz = 0.0
        if dz < -1e-6:
            best = -oz / dz
            hit = -1
            nz = 1.0
        t = pix_tile[p]
        for j in range(offsets[t], offsets[t + 1]):
            k = indices[j]
            ty = kind[k]
            if ty == 0:
                th, ax, ay, az = _hit_box(ox, oy, oz, dx, dy, dz, centre[k, 0], centre[k, 1], centre[k, 2],
                                          half[k, 0], half[k, 1], half[k, 2], cossin[k, 0], cossin[k, 1])
            elif ty == 1:
                th, ax, ay, az = _hit_cylinder(ox, oy, oz, dx, dy, dz, centre[k, 0], centre[k, 1], centre[k, 2],
                                               half[k, 0], half[k, 2])
            else:
                th, ax, ay, az = _hit_ellipsoid(ox, oy, oz, dx, dy, dz, centre[k, 0], centre[k, 1], centre[k, 2],
                                                half[k, 0], half[k, 1], half[k, 2])
            if th > 0.0 and th < best:
                best = th
                hit = k
                nx, ny, nz = ax, ay, az
        if hit == -2:
            # sky: gradient from the horizon colour to the zenith colour
            e = max(0.0, dz)
            w = math.sqrt(e)
            out_rgb[p, 0] = hor_r * (1 - w) + zen_r * w
            out_rgb[p, 1] = hor_g * (1 - w) + zen_g * w
            out_rgb[p, 2] = hor_b * (1 - w) + zen_b * w
            out_depth[p] = SKY_DEPTH
            out_cls[p] = 1
            continue
        px_, py_, pz_ = ox + best * dx, oy + best * dy, oz + best * dz
        em = 0.0
        if hit == -1:
            out_cls[p] = 2
            # level of detail from the texel footprint on the ground
            foot = best * pixel_angle / max(-dz, 0.02)
            gx = (px_ - win_origin[0]) / tile_m
            gy = (py_ - win_origin[1]) / tile_m
            ix = int(math.floor(gx))
            iy = int(math.floor(gy))
            if ix < 0 or iy < 0 or ix >= g_size or iy >= g_size or slot_grid[iy, ix] < 0:
                ar, ag, ab = 0.24, 0.36, 0.14
            else:
                slot = slot_grid[iy, ix]
                lx = (gx - ix) * tile_m
                ly = (gy - iy) * tile_m
                if foot < 2.0 * res[0]:
                    ar, ag, ab = _sample_level(atlas0, slot, lx / res[0], ly / res[0])
                elif foot < 2.0 * res[1]:
                    ar, ag, ab = _sample_level(atlas1, slot, lx / res[1], ly / res[1])
                else:
                    ar, ag, ab = _sample_level(atlas2, slot, lx / res[2], ly / res[2])
            if wet > 0.0:
                f = 1.0 - 0.35 * wet
                ar, ag, ab = ar * f, ag * f, ab * f
        else:
            out_cls[p] = cls[hit]
            out_iid[p] = iid[hit]
            ar, ag, ab = colour[hit, 0], colour[hit, 1], colour[hit, 2]
            em = emission[hit]
        # Lambert sun + hemispheric ambient
        lam = max(0.0, nx * sun_x + ny * sun_y + nz * sun_z)
        hemi = 0.55 + 0.45 * nz
        lr = amb_r * hemi + sun_r * lam
        lg = amb_g * hemi + sun_g * lam
        lb = amb_b * hemi + sun_b * lam
        if head_on > 0.0:
            vx, vy, vz = px_ - hx_, py_ - hy_, pz_ - hz_
            dist = math.sqrt(vx * vx + vy * vy + vz * vz) + 1e-3
            cosax = (vx * hdx + vy * hdy) / dist
            if cosax > 0.5:
                beam = head_on * (cosax - 0.5) * 2.0 / (1.0 + (dist / 9.0) ** 2)
                facing = max(0.0, -(nx * vx + ny * vy + nz * vz) / dist)
                lr += beam * facing * 1.0
                lg += beam * facing * 0.95
                lb += beam * facing * 0.85
        cr = ar * lr + em * glow * ar
        cg = ag * lg + em * glow * ag
        cb = ab * lb + em * glow * ab
        if fog_dist > 0.0:
            f = math.exp(-best / fog_dist)
            cr = cr * f + hor_r * (1 - f)
            cg = cg * f + hor_g * (1 - f)
            cb = cb * f + hor_b * (1 - f)
        out_rgb[p, 0] = cr
        out_rgb[p, 1] = cg
        out_rgb[p, 2] = cb
        out_depth[p] = best
    return out_rgb, out_depth, out_iid, out_cls
