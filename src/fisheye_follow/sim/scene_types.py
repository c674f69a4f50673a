"""The data the world hands the renderer: ground layers and 3D primitives, in the world frame.

World frame: x, y on the ground plane (metres), z up; yaw counter-clockwise from +x. These types
are the contract between the world builders (roads, props, road users, vehicles) and the renderer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np


class InstanceClass(IntEnum):
    """Per-pixel class of what a ray hits (the renderer's ``class`` channel)."""

    INVALID = 0  # outside the lens circle
    SKY = 1
    GROUND = 2  # road, markings, sidewalk, grass
    STATIC = 3  # poles, trees, buildings, curbs, parked cars, obstacles
    LEAD = 4
    VEHICLE = 5  # other moving vehicles
    CYCLIST = 6
    PEDESTRIAN = 7


class Material(IntEnum):
    """Ground materials, painted in layer order."""

    GRASS = 0
    ASPHALT = 1
    SIDEWALK = 2
    CURB = 3
    MARKING_WHITE = 4
    MARKING_YELLOW = 5
    DIRT = 6
    ISLAND = 7  # roundabout centre / traffic island (grass behind a curb)


@dataclass
class GroundLayer:
    """What is painted on the ground plane, in drawing order.

    ``polygons``: (outline ``(P, 2)`` metres, Material) filled in order (later ones on top).
    ``lines``: (points ``(P, 2)``, width_m, Material, dash) where dash is None for a solid line or
    ``(on_m, off_m)`` for a dashed one.
    """

    polygons: list[tuple[np.ndarray, Material]] = field(default_factory=list)
    lines: list[tuple[np.ndarray, float, Material, tuple[float, float] | None]] = field(default_factory=list)

    def extend(self, other: "GroundLayer") -> None:
        self.polygons.extend(other.polygons)
        self.lines.extend(other.lines)


def _f32(x, shape):
    a = np.asarray(x, dtype=np.float32)
    return a.reshape(shape)


@dataclass
class Primitives:
    """Struct-of-arrays of 3D shapes. All lengths in metres, colours linear RGB in [0, 1].

    boxes:      centre ``(N, 3)`` (z is the centre height), half extents ``(N, 3)`` along the box's
                own x (forward), y (left), z (up) axes, yaw ``(N,)`` about world z.
    cylinders:  vertical; base centre ``(M, 3)`` (x, y, z of the bottom), radius ``(M,)``, height ``(M,)``.
    ellipsoids: axis-aligned; centre ``(K, 3)``, radii ``(K, 3)``.
    Each shape has a colour ``(.., 3)``, an ``emission`` in [0, 1] (1 = a light that glows at night),
    an instance id (int32, unique per object; 0 is reserved for "none") and an InstanceClass.
    """

    box_centre: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    box_half: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    box_yaw: np.ndarray = field(default_factory=lambda: np.zeros((0,), np.float32))
    box_colour: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    box_emission: np.ndarray = field(default_factory=lambda: np.zeros((0,), np.float32))
    box_id: np.ndarray = field(default_factory=lambda: np.zeros((0,), np.int32))
    box_class: np.ndarray = field(default_factory=lambda: np.zeros((0,), np.int8))
    cyl_base: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    cyl_radius: np.ndarray = field(default_factory=lambda: np.zeros((0,), np.float32))
    cyl_height: np.ndarray = field(default_factory=lambda: np.zeros((0,), np.float32))
    cyl_colour: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    cyl_emission: np.ndarray = field(default_factory=lambda: np.zeros((0,), np.float32))
    cyl_id: np.ndarray = field(default_factory=lambda: np.zeros((0,), np.int32))
    cyl_class: np.ndarray = field(default_factory=lambda: np.zeros((0,), np.int8))
    ell_centre: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    ell_radii: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    ell_colour: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    ell_emission: np.ndarray = field(default_factory=lambda: np.zeros((0,), np.float32))
    ell_id: np.ndarray = field(default_factory=lambda: np.zeros((0,), np.int32))
    ell_class: np.ndarray = field(default_factory=lambda: np.zeros((0,), np.int8))

    # -------------------------------------------------------------- builders
    @staticmethod
    def box(centre, half, yaw, colour, instance_id, cls, emission=0.0) -> "Primitives":
        """One oriented box."""
        return Primitives(box_centre=_f32(centre, (1, 3)), box_half=_f32(half, (1, 3)), box_yaw=_f32(yaw, (1,)),
                          box_colour=_f32(colour, (1, 3)), box_emission=_f32(emission, (1,)),
                          box_id=np.array([instance_id], np.int32), box_class=np.array([int(cls)], np.int8))

    @staticmethod
    def cylinder(base, radius, height, colour, instance_id, cls, emission=0.0) -> "Primitives":
        """One vertical cylinder standing on ``base``."""
        return Primitives(cyl_base=_f32(base, (1, 3)), cyl_radius=_f32(radius, (1,)), cyl_height=_f32(height, (1,)),
                          cyl_colour=_f32(colour, (1, 3)), cyl_emission=_f32(emission, (1,)),
                          cyl_id=np.array([instance_id], np.int32), cyl_class=np.array([int(cls)], np.int8))

    @staticmethod
    def ellipsoid(centre, radii, colour, instance_id, cls, emission=0.0) -> "Primitives":
        """One axis-aligned ellipsoid."""
        return Primitives(ell_centre=_f32(centre, (1, 3)), ell_radii=_f32(radii, (1, 3)),
                          ell_colour=_f32(colour, (1, 3)), ell_emission=_f32(emission, (1,)),
                          ell_id=np.array([instance_id], np.int32), ell_class=np.array([int(cls)], np.int8))

    @staticmethod
    def concat(parts: list["Primitives"]) -> "Primitives":
        """All shapes of ``parts`` in one struct."""
        parts = [p for p in parts if p is not None]
        if not parts:
            return Primitives()
        names = Primitives.__dataclass_fields__.keys()
        return Primitives(**{n: np.concatenate([getattr(p, n) for p in parts], axis=0) for n in names})

    @property
    def counts(self) -> tuple[int, int, int]:
        """(boxes, cylinders, ellipsoids)."""
        return len(self.box_yaw), len(self.cyl_radius), len(self.ell_radii)

    def __len__(self) -> int:
        return sum(self.counts)

    def select_near(self, xy, radius_m: float) -> "Primitives":
        """The shapes whose centre lies within ``radius_m`` (plus their own size) of ``xy``."""
        xy = np.asarray(xy, np.float32)

        def keep(centres, size):
            return np.hypot(centres[:, 0] - xy[0], centres[:, 1] - xy[1]) <= radius_m + size

        kb = keep(self.box_centre, np.linalg.norm(self.box_half[:, :2], axis=1))
        kc = keep(self.cyl_base, self.cyl_radius)
        ke = keep(self.ell_centre, self.ell_radii[:, :2].max(axis=1) if len(self.ell_radii) else self.ell_radii[:, 0])
        out = {}
        for n in Primitives.__dataclass_fields__:
            mask = kb if n.startswith("box") else kc if n.startswith("cyl") else ke
            out[n] = getattr(self, n)[mask]
        return Primitives(**out)
