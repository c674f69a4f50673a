"""Static props along the road, placed at random but reproducibly from a numpy Generator.

Props: street lamps (with emissive lamp heads, for night), utility poles, traffic signs, trees
(trunk cylinder + crown ellipsoid), bushes, buildings (with window bands that may be lit at night),
fences and walls, parked cars, and plants on roundabout islands. Every prop is one object with its
own instance id (InstanceClass.STATIC) and one or more ground footprints (convex, counter-clockwise
polygons in metres) for collision checks.

Rules (see :func:`place_scenery`):

* nothing stands on asphalt, curbs or dirt shoulders (poles, lamps and signs may stand on
  sidewalks; everything else stays off them too);
* the whole horizontal extent of a prop (a tree's crown included) keeps at least
  :data:`LEAD_CLEARANCE_M` from the lead's swept path, i.e. that plus half the lead's width from the
  lead path's centreline;
* props do not overlap each other;
* the one exception is a scenario's *narrow obstacles* (:class:`NarrowObstacles`): parked cars,
  barriers and cones placed on purpose exactly ``clearance_m`` from the lead's swept path.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import FisheyeFollowError
from ..protocol import LEAD_CAR
from .collision import box_footprint, circle_footprint
from .road import CURB_M, MaterialRaster, Road, RoadStrip, SegmentIndex, ground_bounds
from .scene_types import InstanceClass, Material, Primitives

#: Minimum distance (m) of any prop from the lead's swept path (outside narrow obstacles).
LEAD_CLEARANCE_M = 1.0
#: Half the lead's width (m): the swept path is the lead path +- this.
LEAD_HALF_WIDTH_M = 0.5 * LEAD_CAR.width_m
#: Resolution (m) of the material and occupancy grids used for placement.
RASTER_RES_M = 0.25

#: Expected number per 100 m of road side at density 1.
RATES_PER_100M = {"tree": 6.0, "bush": 4.0, "building": 1.6, "fence": 0.6, "parked_car": 1.5, "pole": 0.8,
                  "sign": 1.0}
#: Spacing of street lamps along a strip at density 1 (m).
LAMP_SPACING_M = 32.0

BUILDING_RGB = np.array([(0.78, 0.72, 0.62), (0.62, 0.62, 0.64), (0.85, 0.84, 0.80), (0.55, 0.30, 0.24),
                         (0.80, 0.74, 0.52), (0.56, 0.66, 0.74), (0.70, 0.62, 0.56), (0.45, 0.44, 0.42)])
SIGN_RGB = np.array([(0.75, 0.08, 0.08), (0.08, 0.25, 0.70), (0.90, 0.75, 0.08), (0.92, 0.92, 0.92),
                     (0.08, 0.45, 0.20)])
LEAF_RGB = np.array([(0.16, 0.34, 0.12), (0.22, 0.40, 0.14), (0.12, 0.28, 0.10), (0.30, 0.42, 0.16)])
FENCE_RGB = np.array([(0.60, 0.60, 0.58), (0.50, 0.30, 0.22), (0.12, 0.20, 0.14), (0.10, 0.10, 0.10),
                      (0.72, 0.68, 0.60)])


# ----------------------------------------------------------------------------- spec of narrow obstacles
@dataclass(frozen=True)
class NarrowObstacles:
    """A row of obstacles beside the lead's path, ``clearance_m`` from its swept path.

    Attributes:
        start_m, end_m: arc-length range on the lead path (m) the row covers.
        side: "right" or "left" of the lead's direction of travel.
        clearance_m: gap (m) between the lead's swept path (centreline +- half its width) and the
            obstacles' near sides.
        kinds: obstacle kinds to mix, from "car", "barrier", "cone".
    """

    start_m: float
    end_m: float
    side: str = "right"
    clearance_m: float = 0.2
    kinds: tuple[str, ...] = ("car", "barrier", "cone")

    @staticmethod
    def from_dict(d: dict, where: str = "narrow_obstacles") -> "NarrowObstacles":
        if not isinstance(d, dict):
            raise FisheyeFollowError(f"{where}: must be a dict, got {type(d).__name__}")
        allowed = set(NarrowObstacles.__dataclass_fields__)
        if set(d) - allowed:
            raise FisheyeFollowError(f"{where}: unknown keys {sorted(set(d) - allowed)}; allowed: {sorted(allowed)}")
        try:
            start, end = float(d["start_m"]), float(d["end_m"])
            clearance = float(d.get("clearance_m", 0.2))
        except KeyError as e:
            raise FisheyeFollowError(f"{where}: '{e.args[0]}' is required") from None
        except (TypeError, ValueError):
            raise FisheyeFollowError(f"{where}: start_m, end_m and clearance_m must be numbers") from None
        side = d.get("side", "right")
        kinds = tuple(d.get("kinds", ("car", "barrier", "cone")))
        if side not in ("left", "right"):
            raise FisheyeFollowError(f"{where}: 'side' must be 'left' or 'right', got {side!r}")
        if not (0 <= start < end):
            raise FisheyeFollowError(f"{where}: need 0 <= start_m < end_m, got {start:g}, {end:g}")
        if not (0.0 <= clearance <= 5.0):
            raise FisheyeFollowError(f"{where}: 'clearance_m' must be in [0, 5], got {clearance:g}")
        bad = [k for k in kinds if k not in ("car", "barrier", "cone")]
        if not kinds or bad:
            raise FisheyeFollowError(f"{where}: 'kinds' must be a non-empty list of 'car', 'barrier', 'cone', "
                                     f"got {list(kinds)}")
        return NarrowObstacles(start, end, side, clearance, kinds)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["kinds"] = list(self.kinds)
        return d


# ----------------------------------------------------------------------------- results
@dataclass
class Scenery:
    """Placed props.

    Attributes:
        primitives: all their shapes.
        footprints: ground footprints ``(P, 2)`` (m), convex and counter-clockwise, for collisions.
        kinds: kind of the prop of each footprint ("tree", "building", "narrow_car", ...).
        ids: instance id of the prop of each footprint.
        next_id: the first instance id not used.
    """

    primitives: Primitives
    footprints: list[np.ndarray]
    kinds: list[str]
    ids: list[int]
    next_id: int


@dataclass
class _Prop:
    """A candidate prop before it gets an id.

    ``base``: ground footprints; ``extent``: its whole horizontal extent (for clearance and
    overlap checks); ``forbid``: materials its base must not touch, grown by ``margin_m``;
    ``make(id)`` builds its primitives.
    """

    kind: str
    base: list[np.ndarray]
    extent: list[np.ndarray]
    make: object
    forbid: tuple[Material, ...]
    margin_m: float = 0.3


OFF_ROAD = (Material.ASPHALT, Material.CURB, Material.DIRT, Material.ISLAND)
OFF_PAVED = OFF_ROAD + (Material.SIDEWALK,)
ISLAND_ONLY = (Material.GRASS, Material.ASPHALT, Material.CURB, Material.DIRT, Material.SIDEWALK)


def _ccw(poly: np.ndarray) -> np.ndarray:
    x, y = poly[:, 0], poly[:, 1]
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    return poly if area >= 0 else poly[::-1].copy()


def _ellipse(cx, cy, a, b, n=12) -> np.ndarray:
    """Axis-aligned ellipse polygon circumscribing the ellipse (n sides, counter-clockwise)."""
    k = 1.0 / math.cos(math.pi / n)
    t = 2 * math.pi * (np.arange(n) + 0.5) / n
    return np.stack([cx + k * a * np.cos(t), cy + k * b * np.sin(t)], 1)


# ----------------------------------------------------------------------------- prop makers
def _lamp(x, y, h, side, rng) -> _Prop:
    height = rng.uniform(6.0, 9.0)
    arm = rng.uniform(0.8, 1.8)
    to_road = -side * np.array([-math.sin(h), math.cos(h)])
    hx, hy = x + to_road[0] * arm, y + to_road[1] * arm
    yaw = math.atan2(to_road[1], to_road[0])
    grey = (0.42, 0.43, 0.45)

    def make(i):
        return Primitives.concat([
            Primitives.cylinder((x, y, 0.0), 0.08, height, grey, i, InstanceClass.STATIC),
            Primitives.box((x + to_road[0] * arm / 2, y + to_road[1] * arm / 2, height - 0.1), (arm / 2, 0.04, 0.04),
                           yaw, grey, i, InstanceClass.STATIC),
            Primitives.ellipsoid((hx, hy, height - 0.22), (0.32, 0.32, 0.10), (1.0, 0.92, 0.72), i,
                                 InstanceClass.STATIC, emission=1.0),
        ])
    base = [circle_footprint(x, y, 0.1, 8)]
    return _Prop("lamp", base, base, make, OFF_ROAD, 0.2)


def _pole(x, y, h, side, rng) -> _Prop:
    height, r = rng.uniform(7.0, 10.0), rng.uniform(0.11, 0.15)
    colour = (0.38, 0.30, 0.22) if rng.random() < 0.5 else (0.55, 0.55, 0.55)

    def make(i):
        return Primitives.concat([
            Primitives.cylinder((x, y, 0.0), r, height, colour, i, InstanceClass.STATIC),
            Primitives.box((x, y, height - 0.6), (0.05, 0.8, 0.05), h, colour, i,
                           InstanceClass.STATIC),
        ])
    base = [circle_footprint(x, y, r, 8)]
    return _Prop("pole", base, base, make, OFF_ROAD, 0.2)


def _sign(x, y, h, side, rng) -> _Prop:
    height = rng.uniform(2.1, 2.7)
    size = rng.uniform(0.28, 0.42)
    colour = SIGN_RGB[rng.integers(len(SIGN_RGB))]

    def make(i):
        return Primitives.concat([
            Primitives.cylinder((x, y, 0.0), 0.035, height, (0.6, 0.6, 0.62), i, InstanceClass.STATIC),
            Primitives.box((x, y, height), (0.015, size + 0.04, size + 0.04), h, (0.92, 0.92, 0.92), i,
                           InstanceClass.STATIC),
            Primitives.box((x - 0.02 * math.cos(h), y - 0.02 * math.sin(h), height), (0.01, size, size), h, colour,
                           i, InstanceClass.STATIC),
        ])
    return _Prop("sign", [circle_footprint(x, y, 0.05, 8)], [circle_footprint(x, y, size + 0.05, 8)], make,
                 OFF_ROAD, 0.2)


def _tree(x, y, h, side, rng) -> _Prop:
    trunk_r, trunk_h = rng.uniform(0.12, 0.28), rng.uniform(1.8, 3.5)
    crown_r, crown_h = rng.uniform(1.2, 3.0), rng.uniform(1.2, 2.8)
    conifer = rng.random() < 0.25
    leaf = LEAF_RGB[rng.integers(len(LEAF_RGB))] * rng.uniform(0.85, 1.1)
    bark = (0.30, 0.22, 0.15)
    if conifer:
        crown_r *= 0.6

    def make(i):
        parts = [Primitives.cylinder((x, y, 0.0), trunk_r, trunk_h + 0.5 * crown_h, bark, i, InstanceClass.STATIC)]
        if conifer:
            for k in range(3):
                f = 1.0 - 0.3 * k
                parts.append(Primitives.ellipsoid((x, y, trunk_h + (0.4 + 0.9 * k) * crown_h * 0.8),
                                                  (crown_r * f, crown_r * f, crown_h * 0.55), leaf, i,
                                                  InstanceClass.STATIC))
        else:
            parts.append(Primitives.ellipsoid((x, y, trunk_h + 0.75 * crown_h), (crown_r, crown_r, crown_h), leaf, i,
                                              InstanceClass.STATIC))
        return Primitives.concat(parts)
    return _Prop("tree", [circle_footprint(x, y, trunk_r, 8)], [circle_footprint(x, y, crown_r, 12)], make,
                 OFF_PAVED, 0.3)


def _bush(x, y, h, side, rng) -> _Prop:
    a, b, c = rng.uniform(0.4, 1.4), rng.uniform(0.4, 1.4), rng.uniform(0.4, 1.0)
    leaf = LEAF_RGB[rng.integers(len(LEAF_RGB))] * rng.uniform(0.8, 1.1)

    def make(i):
        return Primitives.ellipsoid((x, y, 0.8 * c), (a, b, c), leaf, i, InstanceClass.STATIC)
    poly = _ellipse(x, y, a, b)
    return _Prop("bush", [poly], [poly], make, OFF_PAVED, 0.3)


def _building(x, y, h, side, rng, length, depth) -> _Prop:
    tall = rng.random() < 0.35
    height = rng.uniform(10.0, 30.0) if tall else rng.uniform(3.5, 9.0)
    colour = BUILDING_RGB[rng.integers(len(BUILDING_RGB))] * rng.uniform(0.85, 1.1)
    floors = max(1, int(height // 3.0))
    lit = rng.random(floors) < 0.4
    facade = -side * np.array([-math.sin(h), math.cos(h)])  # towards the road

    def make(i):
        parts = [Primitives.box((x, y, height / 2), (length / 2, depth / 2, height / 2), h, np.clip(colour, 0, 1), i,
                                InstanceClass.STATIC)]
        if not tall:
            parts.append(Primitives.box((x, y, height + 0.15), (length / 2 + 0.3, depth / 2 + 0.3, 0.15), h,
                                        (0.25, 0.22, 0.22), i, InstanceClass.STATIC))
        fx, fy = x + facade[0] * (depth / 2 + 0.03), y + facade[1] * (depth / 2 + 0.03)
        for k in range(floors):
            z = 3.0 * k + 1.7
            if z + 0.6 > height:
                break
            parts.append(Primitives.box((fx, fy, z), (0.4 * length, 0.03, 0.6), h, (0.12, 0.15, 0.18), i,
                                        InstanceClass.STATIC, emission=0.6 if lit[k] else 0.0))
        return Primitives.concat(parts)
    base = _ccw(box_footprint(x, y, h, length, depth))
    return _Prop("building", [base], [box_footprint(x, y, h, length + 1.0, depth + 1.0)], make, OFF_PAVED, 1.5)


def _parked_car(x, y, h, side, rng) -> _Prop:
    from .vehicle_shapes import random_car_style, car_primitives

    style = random_car_style(rng)
    yaw = h if rng.random() < 0.7 else h + math.pi
    d = np.array([math.cos(yaw), math.sin(yaw)])
    rx, ry = x - d[0] * (style.length_m / 2 - style.rear_overhang_m), y - d[1] * (style.length_m / 2 - style.rear_overhang_m)

    def make(i):
        return car_primitives(rx, ry, yaw, style, i, InstanceClass.STATIC)
    base = _ccw(box_footprint(x, y, yaw, style.length_m, style.width_m))
    return _Prop("parked_car", [base], [base], make, OFF_PAVED, 0.3)


# ----------------------------------------------------------------------------- placement
class _Placer:
    """Checks candidates against the ground, the lead's path and the props placed so far."""

    def __init__(self, road: Road, rng: np.random.Generator, first_id: int):
        self.road, self.rng = road, rng
        ground = road.ground_layer()
        self.raster = MaterialRaster(ground, ground_bounds(ground, 60.0), RASTER_RES_M)
        self.occupied = np.zeros_like(self.raster.material, dtype=bool)
        self.lead = SegmentIndex(road.lead_path.xy)
        self.parts: list[Primitives] = []
        self.footprints: list[np.ndarray] = []
        self.kinds: list[str] = []
        self.ids: list[int] = []
        self.next_id = first_id

    def fits(self, prop: _Prop) -> bool:
        forbid = self.raster.mask(prop.forbid, prop.margin_m)
        if any(self.raster.polygon_hits(p, forbid) for p in prop.base):
            return False
        need = LEAD_HALF_WIDTH_M + LEAD_CLEARANCE_M
        if any(self.lead.polygon_distance(p, need) < need for p in prop.extent):
            return False
        return not any(self.raster.polygon_hits(p, self.occupied) for p in prop.extent)

    def accept(self, prop: _Prop, kind: str | None = None) -> int:
        i = self.next_id
        self.next_id += 1
        self.parts.append(prop.make(i))
        for p in prop.base:
            self.footprints.append(_ccw(np.asarray(p, np.float64)))
            self.kinds.append(kind or prop.kind)
            self.ids.append(i)
        for p in prop.extent:
            self.raster.fill(p, self.occupied)
        return i

    def try_place(self, prop: _Prop) -> bool:
        if self.fits(prop):
            self.accept(prop)
            return True
        return False

    def result(self) -> Scenery:
        return Scenery(Primitives.concat(self.parts), self.footprints, self.kinds, self.ids, self.next_id)


@dataclass
class _Side:
    """One side of a strip: positions at arc length s and lateral distance beyond the asphalt edge."""

    strip: RoadStrip
    sign: float  # +1 left of the axis, -1 right

    def at(self, s: float, beyond_edge_m: float):
        """(x, y, heading) of the point ``beyond_edge_m`` outside the asphalt edge at axis arc length s."""
        st = self.strip
        k = int(np.clip(np.searchsorted(st.s, s), 1, len(st.s) - 1))
        t = (s - st.s[k - 1]) / max(st.s[k] - st.s[k - 1], 1e-9)
        edge = (st.left_half if self.sign > 0 else st.right_half)
        e = (1 - t) * edge[k - 1] + t * edge[k]
        p = (1 - t) * st.axis_xy[k - 1] + t * st.axis_xy[k]
        n = (1 - t) * st.normal[k - 1] + t * st.normal[k]
        n /= np.linalg.norm(n)
        q = p + self.sign * (e + beyond_edge_m) * n
        d = st.axis_xy[k] - st.axis_xy[k - 1]
        return float(q[0]), float(q[1]), math.atan2(d[1], d[0])


def _cross_section(style):
    """Distances beyond the asphalt edge (m): curb end, sidewalk start/end, outer end of paving."""
    c = CURB_M if style.curb else 0.0
    walk0 = c + style.verge_m
    walk1 = walk0 + style.sidewalk_m
    outer = walk1 + style.shoulder_m
    return c, walk0, walk1, outer


def _pole_offset(style) -> float:
    """Where poles, lamps and signs stand beyond the asphalt edge (m)."""
    c, walk0, walk1, outer = _cross_section(style)
    if style.sidewalk_m >= 1.0:
        return walk0 + 0.45
    if style.verge_m >= 1.0:
        return c + 0.5 * style.verge_m
    return outer + 0.7


def _place_along_strip(placer: _Placer, strip: RoadStrip, style, density: float) -> None:
    rng = placer.rng
    L = float(strip.s[-1])
    c, walk0, walk1, outer = _cross_section(style)
    pole_off = _pole_offset(style)
    for sign in (1.0, -1.0):
        side = _Side(strip, sign)
        # street lamps at regular spacing, on one side of most strips
        if density > 0 and (sign < 0 or rng.random() < 0.35):
            spacing = LAMP_SPACING_M / min(density, 2.0)
            for s in np.arange(rng.uniform(0, spacing), L, spacing):
                placer.try_place(_lamp(*side.at(s, pole_off), sign, rng))
        for kind, rate in RATES_PER_100M.items():
            n = rng.poisson(rate * density * L / 100.0)
            for s in np.sort(rng.uniform(0, L, n)):
                if kind == "pole":
                    placer.try_place(_pole(*side.at(s, pole_off + 0.15), sign, rng))
                elif kind == "sign":
                    placer.try_place(_sign(*side.at(s, pole_off + 0.1), sign, rng))
                elif kind == "tree":
                    off = 0.5 * style.verge_m + c if style.verge_m >= 2.0 and rng.random() < 0.6 else \
                        outer + rng.uniform(1.0, 6.0)
                    placer.try_place(_tree(*side.at(s, off), sign, rng))
                elif kind == "bush":
                    placer.try_place(_bush(*side.at(s, outer + rng.uniform(0.8, 5.0)), sign, rng))
                elif kind == "building":
                    length, depth = rng.uniform(8.0, 40.0), rng.uniform(8.0, 18.0)
                    off = outer + rng.uniform(3.0, 14.0) + depth / 2
                    placer.try_place(_building(*side.at(s, off), sign, rng, length, depth))
                elif kind == "parked_car":
                    _place_car_row(placer, side, s, outer + rng.uniform(0.6, 1.4), L)
                elif kind == "fence":
                    _place_fence(placer, side, s, outer + rng.uniform(0.3, 1.2), L)


def _place_car_row(placer: _Placer, side: _Side, s: float, beyond: float, L: float) -> None:
    rng = placer.rng
    for _ in range(int(rng.integers(1, 5))):
        if s > L - 3.0:
            return
        width = 1.9
        x, y, h = side.at(s, beyond + width / 2)
        car = _parked_car(x, y, h, side.sign, rng)
        placer.try_place(car)
        s += 5.0 + rng.uniform(0.6, 1.6)


def _place_fence(placer: _Placer, side: _Side, s0: float, beyond: float, L: float) -> None:
    """A run of fence/wall boxes following the road; one object, truncated where it would not fit."""
    rng = placer.rng
    run = rng.uniform(10.0, 50.0)
    wall = rng.random() < 0.4
    height = rng.uniform(1.2, 2.5) if wall else rng.uniform(0.9, 1.6)
    thick = rng.uniform(0.2, 0.3) if wall else 0.06
    colour = FENCE_RGB[rng.integers(len(FENCE_RGB))]
    seg = 3.0
    boxes = []
    for s in np.arange(s0, min(s0 + run, L - seg), seg):
        x0, y0, _ = side.at(s, beyond + thick / 2)
        x1, y1, _ = side.at(s + seg, beyond + thick / 2)
        cx, cy, yaw = 0.5 * (x0 + x1), 0.5 * (y0 + y1), math.atan2(y1 - y0, x1 - x0)
        length = math.hypot(x1 - x0, y1 - y0) + 0.02
        poly = _ccw(box_footprint(cx, cy, yaw, length, max(thick, 0.1)))
        probe = _Prop("fence", [poly], [poly], None, OFF_PAVED, 0.3)
        if not placer.fits(probe):
            break
        boxes.append((cx, cy, yaw, length, poly))
    if len(boxes) < 2:
        return

    def make(i):
        return Primitives.concat([Primitives.box((cx, cy, height / 2), (length / 2, thick / 2, height / 2), yaw,
                                                 colour, i, InstanceClass.STATIC) for cx, cy, yaw, length, _ in boxes])
    polys = [b[4] for b in boxes]
    placer.accept(_Prop("wall" if wall else "fence", polys, polys, make, OFF_PAVED))


def _place_islands(placer: _Placer, road: Road) -> None:
    """Bushes and a tree or two on roundabout islands."""
    rng = placer.rng
    for j in road.junctions:
        if j.kind != "roundabout" or j.island_radius_m < 3.0:
            continue
        usable = j.island_radius_m - 1.5
        for k in range(int(rng.integers(2, 7))):
            r, a = usable * math.sqrt(rng.random()), rng.uniform(0, 2 * math.pi)
            x, y = j.centre_xy + r * np.array([math.cos(a), math.sin(a)])
            prop = _tree(x, y, 0.0, 1.0, rng) if k == 0 and rng.random() < 0.7 else _bush(x, y, 0.0, 1.0, rng)
            prop.forbid, prop.margin_m = ISLAND_ONLY, 0.2
            placer.try_place(prop)


# ----------------------------------------------------------------------------- narrow obstacles
def _obstacle(kind: str, x, y, h, rng):
    """(footprint, make, width_m, length_m) of a narrow obstacle centred at (x, y), facing h."""
    if kind == "car":
        from .vehicle_shapes import car_primitives, random_car_style

        style = random_car_style(rng)
        d = np.array([math.cos(h), math.sin(h)])
        back = style.length_m / 2 - style.rear_overhang_m

        def make(i, x=x, y=y):
            return car_primitives(x - d[0] * back, y - d[1] * back, h, style, i, InstanceClass.STATIC)
        return style.width_m, style.length_m, make
    if kind == "barrier":
        length = 2.0

        def make(i, x=x, y=y):
            parts = [Primitives.box((x, y, 0.5), (length / 2, 0.15, 0.5), h, (0.85, 0.12, 0.10), i,
                                    InstanceClass.STATIC)]
            parts.append(Primitives.box((x, y, 0.75), (length / 2 + 0.005, 0.155, 0.08), h, (0.95, 0.95, 0.95), i,
                                        InstanceClass.STATIC))
            return Primitives.concat(parts)
        return 0.3, length, make

    def make(i, x=x, y=y):
        return Primitives.concat([
            Primitives.box((x, y, 0.02), (0.2, 0.2, 0.02), h, (0.1, 0.1, 0.1), i, InstanceClass.STATIC),
            Primitives.cylinder((x, y, 0.0), 0.15, 0.72, (0.95, 0.42, 0.05), i, InstanceClass.STATIC),
            Primitives.cylinder((x, y, 0.40), 0.155, 0.12, (0.95, 0.95, 0.95), i, InstanceClass.STATIC),
        ])
    return 0.4, 0.4, make


def _place_narrow(placer: _Placer, road: Road, spec: NarrowObstacles) -> None:
    """Obstacles whose near side is exactly ``clearance_m`` from the lead's swept path."""
    rng, path = placer.rng, road.lead_path
    if spec.end_m > path.length:
        raise FisheyeFollowError(f"narrow_obstacles: end_m {spec.end_m:g} is beyond the route's end "
                                 f"({path.length:.1f} m)")
    sign = -1.0 if spec.side == "right" else 1.0
    target = LEAD_HALF_WIDTH_M + spec.clearance_m
    s = spec.start_m
    while True:
        kind = spec.kinds[int(rng.integers(len(spec.kinds)))]
        width, length, _ = _obstacle(kind, 0.0, 0.0, 0.0, np.random.default_rng(0))
        if s + length > spec.end_m:
            break
        sc = s + length / 2
        h = float(path.heading_at(sc))
        n = np.array([-math.sin(h), math.cos(h)])
        base = path.interpolate(sc)
        lat = target + width / 2
        for _ in range(3):  # push out until the exact distance to the path is the target
            c = base + sign * lat * n
            poly = _footprint(kind, c, h, width, length)
            d = placer.lead.polygon_distance(poly, 10.0)
            lat += target - d
        c = base + sign * lat * n
        _, _, make = _obstacle(kind, float(c[0]), float(c[1]), h, rng)
        poly = _ccw(_footprint(kind, c, h, width, length))
        placer.accept(_Prop("narrow_" + kind, [poly], [poly], make, ()), "narrow_" + kind)
        s += length + rng.uniform(0.4, 1.5)


def _footprint(kind, c, h, width, length) -> np.ndarray:
    if kind == "cone":
        return circle_footprint(float(c[0]), float(c[1]), 0.2, 8)
    return box_footprint(float(c[0]), float(c[1]), h, length, width)


# ----------------------------------------------------------------------------- entry point
def place_scenery(road: Road, rng: np.random.Generator, density: float = 1.0, first_id: int = 2,
                  narrow: NarrowObstacles | None = None) -> Scenery:
    """Place props along all strips of ``road``.

    Args:
        road: the built road.
        rng: the random generator (the result is a pure function of its state).
        density: multiplies the number of props (0 = none, 1 = a typical suburban street, 2 = dense).
        first_id: first instance id to use (ids are consecutive from it).
        narrow: an optional row of obstacles placed exactly ``clearance_m`` from the lead's swept path.
    Returns:
        the placed :class:`Scenery`.
    """
    if not (0.0 <= density <= 3.0):
        raise FisheyeFollowError(f"scenery density must be in [0, 3], got {density:g}")
    placer = _Placer(road, rng, first_id)
    if narrow is not None:
        _place_narrow(placer, road, narrow)
    if density > 0:
        _place_islands(placer, road)
        for strip in road.strips:
            _place_along_strip(placer, strip, road.style, density)
    return placer.result()
