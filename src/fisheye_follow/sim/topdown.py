"""Top-down pictures of a world (matplotlib), drawn to scale in metres, for checking scenarios by eye."""

from __future__ import annotations

import math

import numpy as np

from ..protocol import EGO_CAR, LEAD_CAR
from .path import dash_segments
from .scene_types import Material

#: Colours of the ground materials in the plot.
MATERIAL_COLOUR = {
    Material.GRASS: "#5b7f3a", Material.ASPHALT: "#4a4a4d", Material.SIDEWALK: "#b5afa5",
    Material.CURB: "#d8d6d0", Material.MARKING_WHITE: "#f2f2ee", Material.MARKING_YELLOW: "#e8c02c",
    Material.DIRT: "#8a7150", Material.ISLAND: "#6f9a45",
}
USER_COLOUR = {"pedestrian": "#e0389a", "cyclist": "#19b5e6", "vehicle": "#f08a1c"}


def _line_band(points: np.ndarray, width: float) -> np.ndarray | None:
    """A polygon of ``width`` around a polyline (per-vertex normals)."""
    if len(points) < 2:
        return None
    d = np.gradient(points, axis=0)
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    if np.any(norm < 1e-12):
        return None
    n = np.stack([-d[:, 1], d[:, 0]], 1) / norm * (0.5 * width)
    return np.concatenate([points + n, (points - n)[::-1]])


def _box_corners(c, half, yaw) -> np.ndarray:
    cs, sn = math.cos(yaw), math.sin(yaw)
    local = np.array([[-half[0], -half[1]], [half[0], -half[1]], [half[0], half[1]], [-half[0], half[1]]])
    return c[None, :2] + local @ np.array([[cs, sn], [-sn, cs]])


def _car_rect(x, y, yaw, size) -> np.ndarray:
    cs, sn = math.cos(yaw), math.sin(yaw)
    local = np.array([[-size.rear_overhang_m, -size.width_m / 2], [size.front_bumper_x_m, -size.width_m / 2],
                      [size.front_bumper_x_m, size.width_m / 2], [-size.rear_overhang_m, size.width_m / 2]])
    return np.array([x, y]) + local @ np.array([[cs, sn], [-sn, cs]])


def plot_world_topdown(world, path_png, t_s: float = 0.0, region=None, dpi: int = 100,
                       max_inches: float = 24.0, tracks=()) -> None:
    """Draw a world from above and save it as a PNG.

    Draws the ground polygons and painted lines in their painting order, the static props (boxes,
    cylinders and ellipsoids in their own colours), obstacle footprints (outlined), the road users
    there at time ``t_s`` (all their paths dotted), the lead's route (yellow), and the lead and ego at
    their start.

    Args:
        world: a :class:`~fisheye_follow.sim.scenario.World`.
        path_png: output file.
        t_s: time (s) at which road users are drawn.
        region: ``(xmin, ymin, xmax, ymax)`` to show (m); default the world's bounds. Regions under
            150 m get a 1 m grid, larger ones a 10 m grid.
        tracks: ``(xy (K, 2), colour, label)`` paths to draw on top (the cars' driven paths).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PatchCollection, PolyCollection
    from matplotlib.patches import Circle, Ellipse

    xmin, ymin, xmax, ymax = region if region is not None else world.bounds
    w, h = xmax - xmin, ymax - ymin
    scale = max_inches / max(w, h)
    fig, ax = plt.subplots(figsize=(max(3.0, w * scale), max(3.0, h * scale)), dpi=dpi)
    ax.set_facecolor(MATERIAL_COLOUR[Material.GRASS])

    def visible(pts):
        return pts[:, 0].max() >= xmin and pts[:, 0].min() <= xmax and pts[:, 1].max() >= ymin and \
            pts[:, 1].min() <= ymax

    polys = [(p, m) for p, m in world.ground.polygons if visible(p)]
    run, mats = [], None  # painting order matters: one collection per run of equal material
    for p, m in polys + [(None, None)]:
        if m != mats and run:
            ax.add_collection(PolyCollection(run, facecolors=MATERIAL_COLOUR[mats], edgecolors="none"))
            run = []
        mats = m
        if p is not None:
            run.append(p)
    bands, colours = [], []
    for pts, width, mat, dash in world.ground.lines:
        pts = np.asarray(pts)
        if not visible(pts):
            continue
        for q in ([pts] if dash is None else dash_segments(pts, *dash)):
            band = _line_band(q, width)
            if band is not None:
                bands.append(band)
                colours.append(MATERIAL_COLOUR[mat])
    if bands:
        ax.add_collection(PolyCollection(bands, facecolors=colours, edgecolors="none"))

    pr = world.static_props
    rects = [_box_corners(pr.box_centre[i], pr.box_half[i], pr.box_yaw[i]) for i in range(len(pr.box_yaw))]
    order = np.argsort(pr.box_centre[:, 2] + pr.box_half[:, 2]) if len(rects) else []
    if len(rects):
        ax.add_collection(PolyCollection([rects[i] for i in order], facecolors=pr.box_colour[order].clip(0, 1),
                                         edgecolors="#222222", linewidths=0.2))
    patches = [Circle(c[:2], r) for c, r in zip(pr.cyl_base, pr.cyl_radius)]
    patches += [Ellipse(c[:2], 2 * r[0], 2 * r[1]) for c, r in zip(pr.ell_centre, pr.ell_radii)]
    cols = np.concatenate([pr.cyl_colour, pr.ell_colour]).clip(0, 1)
    if patches:
        ax.add_collection(PatchCollection(patches, facecolors=cols, edgecolors="#222222", linewidths=0.2,
                                          alpha=0.85))
    if world.obstacle_footprints:
        ax.add_collection(PolyCollection(world.obstacle_footprints, facecolors="none", edgecolors="#ff2020",
                                         linewidths=0.4))

    for u in world.road_users:
        colour = USER_COLOUR.get(u.kind, "white")
        ax.plot(u.path.xy[:, 0], u.path.xy[:, 1], ":", color=colour, lw=0.6)
        if u.present_at(t_s):
            ax.add_patch(plt.Polygon(u.footprint_at(t_s), closed=True, fc=colour, ec="black", lw=0.3))

    route = world.lead_route.xy
    ax.add_collection(LineCollection([route], colors="#ffd21f", linewidths=0.8))
    s0 = world.lead_start_s
    lx, ly = world.lead_route.interpolate(s0)
    ax.add_patch(plt.Polygon(_car_rect(lx, ly, float(world.lead_route.heading_at(s0)), LEAD_CAR), closed=True,
                             fc="#d42a2a", ec="black", lw=0.5))
    ex, ey, eyaw, _ = world.ego_start
    ax.add_patch(plt.Polygon(_car_rect(ex, ey, eyaw, EGO_CAR), closed=True, fc="#2a5bd4", ec="black", lw=0.5))

    for xy, colour, name in tracks:  # driven paths, e.g. lead (yellow) and ego (green)
        xy = np.asarray(xy)
        if len(xy):
            ax.plot(xy[:, 0], xy[:, 1], "-", color=colour, lw=1.2, label=name)
    if len(tracks):
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    step = 1.0 if max(w, h) < 150 else 10.0
    from matplotlib.ticker import MultipleLocator

    ax.xaxis.set_minor_locator(MultipleLocator(step))
    ax.yaxis.set_minor_locator(MultipleLocator(step))
    ax.grid(which="minor", color="white", alpha=0.12, lw=0.3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{world.name} (seed {world.seed}), road users at t = {t_s:.1f} s; grid {step:g} m")
    fig.tight_layout()
    fig.savefig(path_png)
    plt.close(fig)
