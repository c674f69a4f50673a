"""Moving road users: pedestrians, cyclists and other vehicles, each on its own path.

A :class:`RoadUser` moves along its path at constant speed from its start time on. A crossing
user waits at its path's start before (beyond the sidewalk) and stands at its end after; the others
(``persistent=False``) are only there while they move: :meth:`RoadUser.present_at` says when, and
their :meth:`RoadUser.primitives_at` is empty otherwise (collision checks should skip them then).

:func:`plan_road_users` places them around the lead's planned drive (route + speed profile):

* **crossing** users cross the road in front of or behind the cars. They are timed from the
  lead's planned position so that they never come within :data:`CROSSING_CLEARANCE_M` of the lead's
  swept path (its path +- half its width) while the lead, or an ego trailing it by up to
  :data:`EGO_GAP_MAX_M` (bumper to bumper), has any part within :data:`PROTECT_RADIUS_M` of the
  crossing point along the path (see :func:`timing_violations`);
* **passing** users walk or ride along the road (same direction or oncoming), on sidewalks, bike
  lanes or the opposite lane, keeping at least :data:`PASSING_CLEARANCE_M` from the lead's swept
  path everywhere on their path (see :func:`path_clearance`).

Instance id 1 is the lead's; road users get consecutive ids from ``first_id`` (>= 2).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import FisheyeFollowError
from ..protocol import EGO_CAR, LEAD_CAR
from .collision import box_footprint
from .path import Polyline
from .road import CURB_M, Road, SegmentIndex
from .scene_types import InstanceClass, Primitives
from .speed_profile import SpeedProfile

KINDS = ("pedestrian", "cyclist", "vehicle")
#: Footprint (length, width) in metres of pedestrians and cyclists, centred on their pose.
BODY_SIZE_M = {"pedestrian": (0.5, 0.6), "cyclist": (1.8, 0.65)}
#: Distance per gait / crank cycle (m): drives the animation phase.
CYCLE_M = {"pedestrian": 1.4, "cyclist": 4.5, "vehicle": 2.0}
CROSSING_CLEARANCE_M = 1.5
PASSING_CLEARANCE_M = 1.2
PROTECT_RADIUS_M = 12.0
EGO_GAP_MIN_M, EGO_GAP_MAX_M = 4.0, 12.0
LEAD_HALF_WIDTH_M = 0.5 * LEAD_CAR.width_m
#: The lead reference point's protected window around a crossing point at lead arc length s_n:
#: ``s_lead in [s_n - AHEAD, s_n + BEHIND]`` puts a part of the lead (front bumper AHEAD - 12 m
#: ahead of its reference point) or of an ego trailing by up to 12 m within 12 m of s_n.
PROTECT_AHEAD_M = PROTECT_RADIUS_M + LEAD_CAR.front_bumper_x_m
PROTECT_BEHIND_M = PROTECT_RADIUS_M + LEAD_CAR.rear_overhang_m + EGO_GAP_MAX_M + EGO_CAR.length_m
#: Keep this much time (s) between a crossing and the protected window.
TIME_MARGIN_S = 1.0

CLOTHES_RGB = np.array([(0.12, 0.12, 0.14), (0.75, 0.10, 0.10), (0.10, 0.25, 0.60), (0.85, 0.85, 0.82),
                        (0.20, 0.45, 0.25), (0.80, 0.60, 0.15), (0.45, 0.45, 0.48), (0.55, 0.25, 0.55)])


# ----------------------------------------------------------------------------- spec
@dataclass(frozen=True)
class RoadUsersSpec:
    """How many road users of each sort a scenario has."""

    crossing_pedestrians: int = 0
    crossing_cyclists: int = 0
    passing_pedestrians: int = 0
    passing_cyclists: int = 0
    oncoming_vehicles: int = 0

    @staticmethod
    def from_dict(d: dict | None, where: str = "road_users") -> "RoadUsersSpec":
        d = {} if d is None else d
        if not isinstance(d, dict):
            raise FisheyeFollowError(f"{where}: must be a dict, got {type(d).__name__}")
        allowed = set(RoadUsersSpec.__dataclass_fields__)
        if set(d) - allowed:
            raise FisheyeFollowError(f"{where}: unknown keys {sorted(set(d) - allowed)}; allowed: {sorted(allowed)}")
        for k, v in d.items():
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 0 <= v <= 300:
                raise FisheyeFollowError(f"{where}: '{k}' must be an integer in [0, 300], got {v!r}")
        return RoadUsersSpec(**{k: int(v) for k, v in d.items()})

    def to_dict(self) -> dict:
        return asdict(self)

    @property
    def total(self) -> int:
        return sum(asdict(self).values())


# ----------------------------------------------------------------------------- one road user
@dataclass
class RoadUser:
    """One moving road user.

    Attributes:
        kind: "pedestrian", "cyclist" or "vehicle".
        instance_id: its id in the renderer's instance channel.
        path: the path of its reference point (feet / between the wheels / rear axle for vehicles).
        speed_mps: its speed while moving.
        start_time_s: when it starts moving (it waits at the path's start before).
        rgb: clothes colour (pedestrians, cyclists).
        role: "crossing", "passing" or "oncoming".
        car_style: a vehicle's :class:`~fisheye_follow.sim.vehicle_shapes.CarStyle`.
        lights_on: a vehicle drives with its lights on.
        persistent: it is there before its start (waiting) and after its end (standing); else it is
            there only while it moves along its path.
    """

    kind: str
    instance_id: int
    path: Polyline
    speed_mps: float
    start_time_s: float
    rgb: tuple[float, float, float] = (0.5, 0.5, 0.5)
    role: str = "passing"
    car_style: object = None
    lights_on: bool = False
    persistent: bool = True

    def distance_at(self, t_s):
        """Distance travelled along the path at time ``t_s`` (m), in [0, path length]."""
        return np.clip(self.speed_mps * (np.asarray(t_s, np.float64) - self.start_time_s), 0.0, self.path.length)

    def pose_at(self, t_s: float) -> tuple[float, float, float]:
        """(x_m, y_m, yaw_rad) at time ``t_s``."""
        d = float(self.distance_at(t_s))
        x, y = self.path.interpolate(d)
        return float(x), float(y), float(self.path.heading_at(min(d, self.path.length - 1e-6)))

    def phase_at(self, t_s: float) -> float:
        """Animation phase (rad) of legs or pedals."""
        return 2 * math.pi * float(self.distance_at(t_s)) / CYCLE_M[self.kind]

    def primitives_at(self, t_s: float) -> Primitives:
        """Its shapes at time ``t_s`` (legs and pedals animated by the distance travelled)."""
        from .vehicle_shapes import car_primitives, cyclist_primitives, pedestrian_primitives

        if not self.present_at(t_s):
            return Primitives()
        x, y, yaw = self.pose_at(t_s)
        if self.kind == "pedestrian":
            return pedestrian_primitives(x, y, yaw, self.rgb, self.instance_id, self.phase_at(t_s))
        if self.kind == "cyclist":
            return cyclist_primitives(x, y, yaw, self.rgb, self.instance_id, self.phase_at(t_s))
        return car_primitives(x, y, yaw, self.car_style, self.instance_id, InstanceClass.VEHICLE,
                              lights_on=self.lights_on)

    def footprint_at(self, t_s: float) -> np.ndarray:
        """Its ground footprint ``(4, 2)`` (m, counter-clockwise) at time ``t_s``."""
        return footprint(self.kind, *self.pose_at(t_s), self.car_style)

    def is_moving(self, t_s: float) -> bool:
        return bool(0.0 < self.speed_mps * (t_s - self.start_time_s) < self.path.length)

    def present_at(self, t_s):
        """Whether it is in the world at time ``t_s`` (scalar or array)."""
        t = np.asarray(t_s, np.float64)
        if self.persistent:
            return np.ones(t.shape, bool) if t.ndim else True
        on = (t >= self.start_time_s) & (t <= self.start_time_s + self.path.length / self.speed_mps)
        return on if t.ndim else bool(on)


def footprint(kind: str, x: float, y: float, yaw: float, car_style=None) -> np.ndarray:
    """Footprint ``(4, 2)`` of a road user at a pose."""
    if kind == "vehicle":
        mid = 0.5 * car_style.length_m - car_style.rear_overhang_m
        return box_footprint(x + mid * math.cos(yaw), y + mid * math.sin(yaw), yaw, car_style.length_m,
                             car_style.width_m)
    length, width = BODY_SIZE_M[kind]
    return box_footprint(x, y, yaw, length, width)


# ----------------------------------------------------------------------------- rules
def lead_arc_length(lead_speed: SpeedProfile, lead_start_s: float):
    """The lead's planned arc length on its route as a function of time: ``f(t) -> s (m)``."""
    return lambda t: lead_start_s + lead_speed.distance_at(t)


def timing_violations(user: RoadUser, road: Road, lead_s_at, times) -> np.ndarray:
    """Times at which a user breaks the crossing rule.

    At time t the user is *near* when its footprint is within :data:`CROSSING_CLEARANCE_M` of the
    lead's swept path; with s_n the lead-path arc length closest to it, it breaks the rule if the
    lead's planned reference point is then within ``[s_n - PROTECT_AHEAD_M, s_n + PROTECT_BEHIND_M]``.
    """
    index = _lead_index(road)
    times = np.asarray(times, np.float64)
    need = LEAD_HALF_WIDTH_M + CROSSING_CLEARANCE_M
    d = user.distance_at(times)
    centres = user.path.interpolate(d)
    coarse = np.isfinite(index.point_distance(centres, need + 2.0))
    if not coarse.any():
        return np.zeros(0)
    t_near = times[coarse]
    polys = np.stack([user.footprint_at(t) for t in t_near])
    near = index.convex_distances(polys, need) < need
    if not near.any():
        return np.zeros(0)
    t_near = t_near[near]
    s_n = road.lead_path.project(centres[coarse][near])[0]
    s_lead = np.asarray(lead_s_at(t_near), np.float64)
    bad = (s_lead >= s_n - PROTECT_AHEAD_M) & (s_lead <= s_n + PROTECT_BEHIND_M)
    return t_near[bad]


def path_clearance(kind: str, path: Polyline, road: Road, car_style=None, step_m: float = 0.5) -> float:
    """Smallest distance (m) from a user's footprint, anywhere along its path, to the lead's swept path
    (``inf`` when it never comes within :data:`PASSING_CLEARANCE_M` + 1 m of it)."""
    index = _lead_index(road)
    s = np.arange(0.0, path.length + 1e-9, step_m)
    xy = path.interpolate(s)
    h = path.heading_at(np.minimum(s, path.length - 1e-6))
    polys = np.stack([footprint(kind, x, y, yaw, car_style) for (x, y), yaw in zip(xy, h)])
    limit = LEAD_HALF_WIDTH_M + PASSING_CLEARANCE_M + 1.0
    return float(index.convex_distances(polys, limit).min()) - LEAD_HALF_WIDTH_M


_INDEX_CACHE: dict[int, tuple[Road, SegmentIndex]] = {}


def _lead_index(road: Road) -> SegmentIndex:
    hit = _INDEX_CACHE.get(id(road))
    if hit is None or hit[0] is not road:
        _INDEX_CACHE.clear()
        hit = (road, SegmentIndex(road.lead_path.xy))
        _INDEX_CACHE[id(road)] = hit
    return hit[1]


# ----------------------------------------------------------------------------- planning
@dataclass
class _Plan:
    road: Road
    lead_s_at: object
    times: np.ndarray  # (T,) planning time grid (s)
    lead_s: np.ndarray  # (T,) the lead's planned arc length at those times
    duration_s: float
    rng: np.random.Generator
    lights_on: bool
    next_id: int
    tracks: list = None  # (positions (T, 2) on ``times``, radius) of the users placed so far
    obstacles: list = None  # static footprints (P, 2) users keep clear of
    _obstacle_index: object = None

    def new_id(self) -> int:
        i = self.next_id
        self.next_id += 1
        return i

    def collides(self, user: RoadUser) -> bool:
        """Whether ``user`` would come closer to a placed user than their bounding circles allow
        (while both are there), or its path would pass through a static obstacle."""
        pos = user.path.interpolate(user.distance_at(self.times))
        here = user.present_at(self.times)
        r = _radius(user)
        for other, there, r2 in self.tracks or []:
            both = here & there
            if both.any() and np.min(np.sum((pos[both] - other[both]) ** 2, axis=1)) < (r + r2 + 0.1) ** 2:
                return True
        if self.obstacles:
            if self._obstacle_index is None:
                centres = np.array([o.mean(0) for o in self.obstacles])
                radii = np.array([np.linalg.norm(o - o.mean(0), axis=1).max() for o in self.obstacles])
                self._obstacle_index = (centres, radii)
            centres, radii = self._obstacle_index
            lo, hi = user.path.xy.min(0) - r - 0.1, user.path.xy.max(0) + r + 0.1
            near = np.nonzero(np.all((centres + radii[:, None] >= lo) & (centres - radii[:, None] <= hi), axis=1))[0]
            if len(near):
                index = SegmentIndex(user.path.xy)
                if any(index.polygon_distance(self.obstacles[k], r + 0.1) < r + 0.1 for k in near):
                    return True
        return False

    def add(self, user: RoadUser) -> None:
        track = (user.path.interpolate(user.distance_at(self.times)), user.present_at(self.times), _radius(user))
        self.tracks = (self.tracks or []) + [track]


def _radius(user: RoadUser) -> float:
    """Radius (m) of a circle around the user's reference point that holds its footprint."""
    if user.kind == "vehicle":
        st = user.car_style
        return math.hypot(max(st.rear_overhang_m, st.length_m - st.rear_overhang_m), 0.5 * st.width_m)
    return 0.5 * math.hypot(*BODY_SIZE_M[user.kind])


def _valid_samples(road: Road) -> np.ndarray:
    """Lead samples in plain road lanes: outside junctions and narrowings."""
    kinds = np.array([p.kind for p in road.pieces])[road.lead_piece]
    ok = ~road.lead_junction & np.isfinite(road.lead_left_m) & (kinds != "narrow")
    ok &= ~road.in_junction(road.lead_path.xy)
    return ok


def _sidewalk_offset(road: Road, k: int, side: float, frac: float) -> float:
    """Lateral offset (m, + left) from the lead path of a point on the sidewalk at sample k."""
    st = road.style
    edge = road.lead_left_m[k] if side > 0 else road.lead_right_m[k]
    c = CURB_M if st.curb else 0.0
    if st.sidewalk_m > 0:
        return side * (edge + c + st.verge_m + frac * st.sidewalk_m)
    return side * (edge + c + st.verge_m + st.shoulder_m + 0.6 + frac * 1.0)


def _time_of_s(plan: _Plan, s: float) -> float:
    """First planned time (s) at which the lead reaches arc length ``s`` (inf if never)."""
    k = int(np.searchsorted(plan.lead_s, s, side="left"))
    return float(plan.times[k]) if k < len(plan.times) else math.inf


def _crossing_user(plan: _Plan, kind: str) -> RoadUser | None:
    """One crossing user, or None if no crossing fits after a few tries."""
    road, rng = plan.road, plan.rng
    ok = _valid_samples(road)
    s_all = road.lead_path.s
    s_lo = plan.lead_s[0] + 6.0
    s_hi = min(plan.lead_s[-1] + 25.0, road.lead_path.length - 10.0)
    cand = np.nonzero(ok & (s_all >= s_lo) & (s_all <= s_hi))[0]
    if len(cand) == 0:
        return None
    speed = rng.uniform(1.0, 1.7) if kind == "pedestrian" else rng.uniform(2.5, 5.0)
    half_len = 0.5 * BODY_SIZE_M[kind][0]
    for _ in range(20):
        k = int(cand[rng.integers(len(cand))])
        side0 = 1.0 if rng.random() < 0.5 else -1.0
        reach = LEAD_HALF_WIDTH_M + CROSSING_CLEARANCE_M + half_len + 0.6
        # from beyond one sidewalk (where it waits, out of the way of those walking along) to beyond the other
        lat0 = side0 * max(abs(_sidewalk_offset(road, k, side0, 1.0)) + rng.uniform(0.8, 2.0), reach)
        lat1 = -side0 * max(abs(_sidewalk_offset(road, k, -side0, 1.0)) + rng.uniform(0.8, 2.0), reach)
        h = road.lead_heading[k]
        n = np.array([-math.sin(h), math.cos(h)])
        t = np.array([math.cos(h), math.sin(h)]) * math.tan(math.radians(rng.uniform(-12, 12)))
        p0 = road.lead_path.xy[k] + lat0 * n
        p1 = road.lead_path.xy[k] + lat1 * n + abs(lat1 - lat0) * t
        if road.in_junction(np.stack([p0, p1])).any():
            continue
        path = Polyline.from_points(np.stack([p0, p1])).resampled(0.25)
        user = RoadUser(kind, 0, path, speed, 0.0, tuple(CLOTHES_RGB[rng.integers(len(CLOTHES_RGB))]), "crossing")
        start = _schedule_crossing(plan, user)
        if start is None:
            continue
        user.start_time_s = start
        if plan.collides(user):
            continue
        if len(timing_violations(user, road, plan.lead_s_at, plan.times)) == 0:
            user.instance_id = plan.new_id()
            return user
    return None


def _schedule_crossing(plan: _Plan, user: RoadUser) -> float | None:
    """A start time that keeps the user's near stretch outside the cars' protected window."""
    road, rng = plan.road, plan.rng
    index = _lead_index(road)
    u = np.arange(0.0, user.path.length + 1e-9, 0.1)
    xy = user.path.interpolate(u)
    r = 0.5 * math.hypot(*BODY_SIZE_M[user.kind])
    near = index.point_distance(xy, 10.0) < LEAD_HALF_WIDTH_M + CROSSING_CLEARANCE_M + r + 0.2
    if not near.any():
        return float(rng.uniform(0.0, plan.duration_s))
    u0, u1 = u[near][0], u[near][-1]
    s_n = road.lead_path.project(xy[near])[0]
    t_a = _time_of_s(plan, s_n.min() - PROTECT_AHEAD_M)
    t_b = _time_of_s(plan, s_n.max() + PROTECT_BEHIND_M + 1e-6)
    v = user.speed_mps
    if not math.isfinite(t_a):  # the cars never get there during the scenario
        return float(rng.uniform(0.0, max(plan.duration_s - u1 / v, 0.0)))
    options = []
    before_latest = t_a - TIME_MARGIN_S - u1 / v
    if before_latest >= 0.0:
        options.append(("before", max(0.0, before_latest - 6.0), before_latest))
    after_earliest = t_b + TIME_MARGIN_S - u0 / v
    if math.isfinite(t_b) and after_earliest < plan.duration_s:
        options.append(("after", after_earliest, after_earliest + 6.0))
    if not options:
        return None
    weights = np.array([0.75 if o[0] == "before" else 0.25 for o in options])
    name, lo, hi = options[int(rng.choice(len(options), p=weights / weights.sum()))]
    return float(rng.uniform(lo, hi))


def _stretch(plan: _Plan, k_mid: int, half_len_m: float, ok: np.ndarray) -> tuple[int, int] | None:
    """Sample range [a, b] around ``k_mid`` of valid samples, up to ``half_len_m`` each way."""
    if not ok[k_mid]:
        return None
    s = plan.road.lead_path.s
    a = b = k_mid
    while a > 0 and ok[a - 1] and s[k_mid] - s[a - 1] <= half_len_m:
        a -= 1
    while b < len(s) - 1 and ok[b + 1] and s[b + 1] - s[k_mid] <= half_len_m:
        b += 1
    return (a, b) if s[b] - s[a] > 8.0 else None


def _passing_user(plan: _Plan, kind: str, oncoming: bool | None = None) -> RoadUser | None:
    """A user moving along the road beside the lead's path, meeting or passing it."""
    road, rng = plan.road, plan.rng
    st = road.style
    ok = _valid_samples(road)
    if kind == "vehicle":
        if st.lanes != 2:
            return None
        from .vehicle_shapes import random_car_style

        car_style = random_car_style(rng)
        speed = rng.uniform(4.0, 9.0)
        oncoming = True
    else:
        car_style = None
        speed = rng.uniform(0.9, 1.7) if kind == "pedestrian" else rng.uniform(2.5, 6.0)
        if oncoming is None:
            oncoming = rng.random() < 0.5
    for _ in range(12):
        t_meet = rng.uniform(1.0, max(plan.duration_s - 1.0, 1.5))
        s_meet = float(plan.lead_s_at(t_meet))
        k_mid = int(np.clip(np.searchsorted(road.lead_path.s, s_meet), 0, len(ok) - 1))
        rng_ab = _stretch(plan, k_mid, max(40.0, speed * 15.0), ok)
        if rng_ab is None:
            continue
        a, b = rng_ab
        ks = np.arange(a, b + 1)
        lat = _passing_lateral(road, ks, kind, oncoming, rng)
        if lat is None:
            continue
        h = road.lead_heading[ks]
        n = np.stack([-np.sin(h), np.cos(h)], 1)
        pts = road.lead_path.xy[ks] + lat[:, None] * n
        if oncoming:
            pts = pts[::-1]
        path = Polyline.from_points(pts)
        if path.length < 8.0:
            continue
        d_meet = float(path.project(road.lead_path.xy[k_mid] + lat[k_mid - a] * n[k_mid - a])[0])
        user = RoadUser(kind, 0, path, speed, t_meet - d_meet / speed,
                        tuple(CLOTHES_RGB[rng.integers(len(CLOTHES_RGB))]), "oncoming" if oncoming else "passing",
                        car_style, plan.lights_on, persistent=False)
        if plan.collides(user) or path_clearance(kind, path, road, car_style) < PASSING_CLEARANCE_M:
            continue
        user.instance_id = plan.new_id()
        return user
    return None


def _passing_lateral(road: Road, ks: np.ndarray, kind: str, oncoming: bool, rng) -> np.ndarray | None:
    """Lateral offsets (m, + left) from the lead path for a user of ``kind`` along samples ``ks``."""
    st = road.style
    left, right = road.lead_left_m[ks], road.lead_right_m[ks]
    if kind == "vehicle":
        return np.full(len(ks), st.lane_width_m)  # centre of the opposite lane
    if kind == "pedestrian":
        side = 1.0 if rng.random() < 0.5 else -1.0
        frac = rng.uniform(0.3, 0.7)
        return np.array([_sidewalk_offset(road, int(k), side, frac) for k in ks])
    # cyclists: bike lane, the opposite lane (oncoming) or the right sidewalk
    if st.bike_lane_m > 0:
        jitter = rng.uniform(-0.5, 0.5) * max(st.bike_lane_m - 1.4, 0.0)
        return left - 0.5 * st.bike_lane_m + jitter if oncoming else -(right - 0.5 * st.bike_lane_m) + jitter
    if oncoming and st.lanes == 2:
        return left - 0.8
    if st.sidewalk_m >= 1.5:
        side = 1.0 if oncoming else -1.0
        return np.array([_sidewalk_offset(road, int(k), side, 0.5) for k in ks])
    return None


def plan_road_users(road: Road, lead_speed: SpeedProfile, lead_start_s: float, spec: RoadUsersSpec,
                    rng: np.random.Generator, duration_s: float, first_id: int = 2,
                    lights_on: bool = False, obstacles=None) -> list[RoadUser]:
    """Place the road users of ``spec`` around the lead's planned drive.

    Args:
        road: the built road (its lead path is the lead's route).
        lead_speed, lead_start_s: the lead's planned speed profile and start arc length (m).
        spec: how many of each sort.
        rng: random generator (the result is a pure function of its state).
        duration_s: the scenario's length (s).
        first_id: the first instance id to use (>= 2; 1 is the lead's).
        lights_on: vehicles drive with lights on (dusk, night).
        obstacles: static footprints ``(P, 2)`` (props) that no user's path may pass through.
    Returns:
        the users that could be placed (one that fits nowhere is left out). Users are placed
        vehicles first, then crossing, then passing ones; none runs into another.
    """
    if first_id < 2:
        raise FisheyeFollowError(f"road users need instance ids >= 2 (1 is the lead's), got first_id={first_id}")
    lead_s_at = lead_arc_length(lead_speed, lead_start_s)
    times = np.arange(0.0, duration_s + 1e-9, 0.1)
    plan = _Plan(road, lead_s_at, times, np.asarray(lead_s_at(times)), duration_s, rng, lights_on, first_id,
                 obstacles=list(obstacles or []))
    users: list[RoadUser] = []
    todo = ([("pass", "vehicle")] * spec.oncoming_vehicles
            + [("cross", "pedestrian")] * spec.crossing_pedestrians + [("cross", "cyclist")] * spec.crossing_cyclists
            + [("pass", "cyclist")] * spec.passing_cyclists + [("pass", "pedestrian")] * spec.passing_pedestrians)
    for mode, kind in todo:
        user = _crossing_user(plan, kind) if mode == "cross" else _passing_user(plan, kind)
        if user is not None:
            plan.add(user)
            users.append(user)
    return users
