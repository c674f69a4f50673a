"""Scenarios as data: the paper's suite, random training scenarios, and the worlds built from them.

A :class:`ScenarioSpec` is plain data (JSON round trip with :meth:`ScenarioSpec.to_dict` /
:meth:`ScenarioSpec.from_dict`): the route's pieces and road style (:mod:`.road`), the lead's speed
phases (:mod:`.speed_profile`), where the lead and the ego start, the conditions (time of day,
rain, camera vibration, image noise, exposure), the scenery density, the road users and tags.
:func:`build_world` turns a spec and a seed into a :class:`World` (same spec and seed: the same
world, bit for bit). The suite ``paper`` (:data:`SUITE_PAPER`) holds every scenario of
``shared/EVALUATION.md``; ``docs/scenarios.md`` lists the choices made where it is silent.
"""

from __future__ import annotations

import copy
import math
import re
import zlib
from dataclasses import asdict, dataclass, field

import numpy as np

from ..errors import FisheyeFollowError
from ..protocol import EGO_CAR, FOLLOWING_POLICY, LEAD_CAR
from .path import Polyline
from .road import ARM_M, Road, RoadStyle, build_road, ground_bounds, parse_route, piece_starts_m
from .road_users import RoadUser, RoadUsersSpec, plan_road_users
from .scene_types import GroundLayer, Primitives
from .scenery import NarrowObstacles, place_scenery
from .speed_profile import SpeedProfile

TIMES_OF_DAY = ("day", "dusk", "night")
#: The lead must still have this much route ahead (m) at the end of a scenario.
END_MARGIN_M = 10.0
#: Distance (m) from the lead's reference point back to the ego's, beyond the bumper gap.
REF_TO_REF_EXTRA_M = LEAD_CAR.rear_overhang_m + EGO_CAR.front_bumper_x_m
# a lead stopping at a junction stands with its reference point this far before the turn starts (the
# stop line is 4.6 m before it, and the lead stops 1 m before the line)
STOP_LINE_BEFORE_TURN_M = 4.6 + LEAD_CAR.front_bumper_x_m + 1.0
JUNCTION_STOP_P = 0.6  # chance that a random scenario's lead (cruise, stop-and-go) stops at an intersection


# ----------------------------------------------------------------------------- conditions
@dataclass(frozen=True)
class Conditions:
    """What the camera sees besides the world.

    Attributes:
        time_of_day: "day", "dusk" or "night".
        rain: 0 (dry) .. 1 (heavy rain, drops on the lens, wet road).
        vibration_deg: standard deviation of the camera's pitch and roll jitter (deg).
        noise_sigma: standard deviation of the image noise (fraction of full scale).
        exposure_jitter: relative standard deviation of frame-to-frame exposure changes.
    """

    time_of_day: str = "day"
    rain: float = 0.0
    vibration_deg: float = 0.3
    noise_sigma: float = 0.01
    exposure_jitter: float = 0.05

    @staticmethod
    def from_dict(d: dict | None, where: str = "conditions") -> "Conditions":
        d = {} if d is None else d
        _keys(d, Conditions.__dataclass_fields__, where)
        c = Conditions(**{k: v for k, v in d.items()})
        c.check(where)
        return c

    def check(self, where: str = "conditions") -> None:
        if self.time_of_day not in TIMES_OF_DAY:
            raise FisheyeFollowError(f"{where}: 'time_of_day' must be one of {list(TIMES_OF_DAY)}, "
                                     f"got {self.time_of_day!r}")
        _num(self.rain, f"{where}: 'rain'", 0.0, 1.0)
        _num(self.vibration_deg, f"{where}: 'vibration_deg'", 0.0, 5.0)
        _num(self.noise_sigma, f"{where}: 'noise_sigma'", 0.0, 0.3)
        _num(self.exposure_jitter, f"{where}: 'exposure_jitter'", 0.0, 1.0)

    def to_dict(self) -> dict:
        return asdict(self)


def _keys(d, allowed, where: str) -> None:
    if not isinstance(d, dict):
        raise FisheyeFollowError(f"{where}: must be a dict, got {type(d).__name__}")
    unknown = sorted(set(d) - set(allowed))
    if unknown:
        raise FisheyeFollowError(f"{where}: unknown keys {unknown}; allowed: {sorted(allowed)}")


def _num(v, what: str, lo: float, hi: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(v):
        raise FisheyeFollowError(f"{what} must be a finite number, got {v!r}")
    if not lo <= v <= hi:
        raise FisheyeFollowError(f"{what} must be in [{lo:g}, {hi:g}], got {v:g}")
    return float(v)


# ----------------------------------------------------------------------------- the spec
@dataclass
class ScenarioSpec:
    """One scenario, as data.

    Attributes:
        name, description: identification (name: lower case letters, digits, ``_ . -``).
        route: piece specs (see :mod:`fisheye_follow.sim.road`).
        road: the road's cross-section.
        lead_phases: the lead's speed phases (``{"speed_mps", "accel_mps2", "duration_s"}``).
        lead_initial_speed_mps: the lead's speed at t = 0.
        lead_start_s_m: where the lead's reference point starts, as arc length on its route (m).
        ego_initial_speed_mps: the ego's speed at t = 0.
        ego_gap_m: bumper-to-bumper gap at t = 0 along the path (m); None = the desired gap
            ``d*(v_ego)`` of the following policy.
        conditions: time of day, rain, vibration, noise, exposure.
        duration_s: length of the scenario (s).
        scenery_density: props per metre relative to a typical street (0 .. 3).
        road_users: counts of crossing/passing pedestrians and cyclists and oncoming vehicles.
        narrow_obstacles: an optional row of obstacles close beside the lead's path.
        start_pose: (x_m, y_m, yaw_deg) of the route's start.
        tags: free labels ("paper", "route_weather", "random", ...).
        metrics: the metrics EVALUATION.md reports for this scenario.
    """

    name: str
    description: str
    route: list[dict]
    road: RoadStyle
    lead_phases: list[dict]
    lead_initial_speed_mps: float
    lead_start_s_m: float
    ego_initial_speed_mps: float
    duration_s: float
    ego_gap_m: float | None = None
    conditions: Conditions = field(default_factory=Conditions)
    scenery_density: float = 1.0
    road_users: RoadUsersSpec = field(default_factory=RoadUsersSpec)
    narrow_obstacles: NarrowObstacles | None = None
    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tags: tuple[str, ...] = ()
    metrics: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        """A JSON-serialisable dict (lists, dicts, numbers, strings, None)."""
        return {
            "name": self.name, "description": self.description, "route": copy.deepcopy(list(self.route)),
            "road": self.road.to_dict(), "lead_phases": copy.deepcopy(list(self.lead_phases)),
            "lead_initial_speed_mps": float(self.lead_initial_speed_mps), "lead_start_s_m": float(self.lead_start_s_m),
            "ego_initial_speed_mps": float(self.ego_initial_speed_mps),
            "ego_gap_m": None if self.ego_gap_m is None else float(self.ego_gap_m),
            "duration_s": float(self.duration_s), "conditions": self.conditions.to_dict(),
            "scenery_density": float(self.scenery_density), "road_users": self.road_users.to_dict(),
            "narrow_obstacles": None if self.narrow_obstacles is None else self.narrow_obstacles.to_dict(),
            "start_pose": [float(v) for v in self.start_pose], "tags": list(self.tags), "metrics": list(self.metrics),
        }

    @staticmethod
    def from_dict(d: dict) -> "ScenarioSpec":
        """Parse and validate a dict (as written by :meth:`to_dict`, or by hand).

        Raises:
            FisheyeFollowError: naming the scenario and the bad field.
        """
        if not isinstance(d, dict):
            raise FisheyeFollowError(f"a scenario must be a dict, got {type(d).__name__}")
        name = d.get("name")
        where = f"scenario {name!r}"
        _keys(d, ScenarioSpec.__dataclass_fields__, where)
        required = ("name", "route", "lead_phases", "duration_s")
        missing = [k for k in required if k not in d]
        if missing:
            raise FisheyeFollowError(f"{where}: missing required fields {missing}")
        nar = d.get("narrow_obstacles")
        pose = d.get("start_pose", (0.0, 0.0, 0.0))
        if not isinstance(pose, (list, tuple)) or len(pose) != 3:
            raise FisheyeFollowError(f"{where}: 'start_pose' must be [x_m, y_m, yaw_deg], got {pose!r}")
        tags, metrics = d.get("tags", ()), d.get("metrics", ())
        for key, v in (("tags", tags), ("metrics", metrics)):
            if not isinstance(v, (list, tuple)) or not all(isinstance(t, str) for t in v):
                raise FisheyeFollowError(f"{where}: '{key}' must be a list of strings, got {v!r}")
        spec = ScenarioSpec(
            name=d["name"], description=d.get("description", ""), route=copy.deepcopy(d["route"]),
            road=RoadStyle.from_dict(d.get("road"), f"{where}: road"), lead_phases=copy.deepcopy(d["lead_phases"]),
            lead_initial_speed_mps=d.get("lead_initial_speed_mps", 0.0), lead_start_s_m=d.get("lead_start_s_m", 15.0),
            ego_initial_speed_mps=d.get("ego_initial_speed_mps", d.get("lead_initial_speed_mps", 0.0)),
            duration_s=d["duration_s"], ego_gap_m=d.get("ego_gap_m"),
            conditions=Conditions.from_dict(d.get("conditions"), f"{where}: conditions"),
            scenery_density=d.get("scenery_density", 1.0),
            road_users=RoadUsersSpec.from_dict(d.get("road_users"), f"{where}: road_users"),
            narrow_obstacles=None if nar is None else NarrowObstacles.from_dict(nar, f"{where}: narrow_obstacles"),
            start_pose=tuple(pose), tags=tuple(tags), metrics=tuple(metrics))
        validate(spec)
        return spec

    def ego_ref_offset_m(self) -> float:
        """Distance along the path from the ego's reference point to the lead's at t = 0 (m)."""
        gap = FOLLOWING_POLICY.desired_gap_m(self.ego_initial_speed_mps) if self.ego_gap_m is None else self.ego_gap_m
        return float(gap) + REF_TO_REF_EXTRA_M


def validate(spec: ScenarioSpec) -> None:
    """Check every field of a spec.

    Raises:
        FisheyeFollowError: naming the scenario and the bad field, e.g.
            ``scenario 'x': route[2] (arc): 'radius_m' must be > 0, got -3``.
    """
    if not isinstance(spec, ScenarioSpec):
        raise FisheyeFollowError(f"expected a ScenarioSpec, got {type(spec).__name__}")
    if not isinstance(spec.name, str) or not re.fullmatch(r"[a-z0-9_.\-]+", spec.name):
        raise FisheyeFollowError(f"scenario name must be a non-empty string of a-z, 0-9, '_', '.', '-', "
                                 f"got {spec.name!r}")
    where = f"scenario {spec.name!r}"
    if not isinstance(spec.description, str):
        raise FisheyeFollowError(f"{where}: 'description' must be a string")
    if not isinstance(spec.road, RoadStyle):
        raise FisheyeFollowError(f"{where}: 'road' must be a RoadStyle (or a dict in from_dict)")
    RoadStyle.from_dict(spec.road.to_dict(), f"{where}: road")
    pieces = parse_route(spec.route, spec.road, f"{where}: route")
    route_len = sum(p.length_m for p in pieces)
    if not isinstance(spec.lead_phases, (list, tuple)) or not spec.lead_phases:
        raise FisheyeFollowError(f"{where}: 'lead_phases' must be a non-empty list of phase dicts")
    v0 = _num(spec.lead_initial_speed_mps, f"{where}: 'lead_initial_speed_mps'", 0.0, 30.0)
    profile = SpeedProfile.from_dicts(spec.lead_phases, v0, f"{where}: lead_phases")
    for i, ph in enumerate(profile.phases):
        if ph.speed_mps > 30.0:
            raise FisheyeFollowError(f"{where}: lead_phases[{i}]: 'speed_mps' must be <= 30, got {ph.speed_mps:g}")
    _num(spec.ego_initial_speed_mps, f"{where}: 'ego_initial_speed_mps'", 0.0, 30.0)
    if spec.ego_gap_m is not None:
        _num(spec.ego_gap_m, f"{where}: 'ego_gap_m'", 0.5, 60.0)
    duration = _num(spec.duration_s, f"{where}: 'duration_s'", 0.05, 3600.0)
    start = _num(spec.lead_start_s_m, f"{where}: 'lead_start_s_m'", 0.0, 1e6)
    if start - spec.ego_ref_offset_m() < 0.0:
        raise FisheyeFollowError(f"{where}: 'lead_start_s_m' {start:g} leaves no room for the ego behind the lead: "
                                 f"it needs >= {spec.ego_ref_offset_m():.2f} m (gap + car lengths)")
    end_s = start + float(profile.distance_at(duration))
    if end_s > route_len - END_MARGIN_M:
        raise FisheyeFollowError(f"{where}: the route is too short: the lead would reach {end_s:.1f} m after "
                                 f"{duration:g} s but the route is {route_len:.1f} m long (need {END_MARGIN_M:g} m "
                                 "to spare); lengthen the route or shorten 'duration_s'")
    if not isinstance(spec.conditions, Conditions):
        raise FisheyeFollowError(f"{where}: 'conditions' must be a Conditions")
    spec.conditions.check(f"{where}: conditions")
    _num(spec.scenery_density, f"{where}: 'scenery_density'", 0.0, 3.0)
    if not isinstance(spec.road_users, RoadUsersSpec):
        raise FisheyeFollowError(f"{where}: 'road_users' must be a RoadUsersSpec")
    RoadUsersSpec.from_dict(spec.road_users.to_dict(), f"{where}: road_users")
    if spec.narrow_obstacles is not None:
        if not isinstance(spec.narrow_obstacles, NarrowObstacles):
            raise FisheyeFollowError(f"{where}: 'narrow_obstacles' must be a NarrowObstacles or None")
        nar = NarrowObstacles.from_dict(spec.narrow_obstacles.to_dict(), f"{where}: narrow_obstacles")
        if nar.end_m > route_len:
            raise FisheyeFollowError(f"{where}: narrow_obstacles: 'end_m' {nar.end_m:g} is beyond the route's end "
                                     f"({route_len:.1f} m)")
    if len(spec.start_pose) != 3:
        raise FisheyeFollowError(f"{where}: 'start_pose' must be (x_m, y_m, yaw_deg)")
    for k, v in zip(("x_m", "y_m", "yaw_deg"), spec.start_pose):
        _num(v, f"{where}: start_pose {k}", -1e6, 1e6)
    for key in ("tags", "metrics"):
        v = getattr(spec, key)
        if not isinstance(v, (list, tuple)) or not all(isinstance(t, str) for t in v):
            raise FisheyeFollowError(f"{where}: '{key}' must be a list of strings")


# ----------------------------------------------------------------------------- speed plans
@dataclass(frozen=True)
class PlanItem:
    """Drive at ``speed_mps`` until arc length ``until_s_m``; ramps use ``accel_mps2``.

    A slower next item makes the lead finish its deceleration at ``until_s_m``; a faster one makes
    it start accelerating there. A stop is an item of speed 0 that stands ``hold_s``.
    """

    speed_mps: float
    until_s_m: float = 0.0
    hold_s: float = 0.0
    accel_mps2: float = 1.0


def phases_for_plan(items: list[PlanItem], start_s_m: float, initial_speed_mps: float) -> list[dict]:
    """Speed phases that drive a distance-based plan (see :class:`PlanItem`) from ``start_s_m``.

    Raises:
        FisheyeFollowError: where an item is too short for its ramps.
    """
    phases = []
    s, v = float(start_s_m), float(initial_speed_mps)
    for i, it in enumerate(items):
        ramp_t = abs(it.speed_mps - v) / it.accel_mps2
        s += 0.5 * (it.speed_mps + v) * ramp_t
        if it.speed_mps <= 0.0:
            hold_t = it.hold_s
        else:
            nxt = items[i + 1] if i + 1 < len(items) else None
            end = it.until_s_m
            if nxt is not None and nxt.speed_mps < it.speed_mps:
                end -= (it.speed_mps ** 2 - nxt.speed_mps ** 2) / (2 * nxt.accel_mps2)
            if end < s - 1e-6:
                raise FisheyeFollowError(f"speed plan item {i}: not enough room to reach {it.speed_mps:g} m/s and "
                                         f"slow down for the next item by {it.until_s_m:.1f} m ({end - s:.1f} m short)")
            hold_t = max(0.0, end - s) / it.speed_mps
            s = max(end, s)
        phases.append({"speed_mps": round(float(it.speed_mps), 4), "accel_mps2": float(it.accel_mps2),
                       "duration_s": round(float(ramp_t + hold_t), 4)})
        v = it.speed_mps
    return phases


def _time_to_reach(profile: SpeedProfile, start_s: float, target_s: float, horizon_s: float = 7200.0) -> float:
    """First time (s) the lead's planned arc length reaches ``target_s`` (the horizon if never)."""
    t = np.arange(0.0, horizon_s, 0.05)
    s = start_s + profile.distance_at(t)
    k = int(np.searchsorted(s, target_s))
    return float(t[min(k, len(t) - 1)])


# ----------------------------------------------------------------------------- the paper suite
CAMPUS_ROAD = {"lanes": 2, "lane_width_m": 3.5, "centre_line": "white", "edge_lines": True, "curb": True,
               "sidewalk_m": 2.5, "verge_m": 1.5}
ROUTE_METRICS = ("avg_e_long", "max_e_long", "avg_e_lat", "max_e_lat", "uj_per_km")
LATERAL_METRICS = ("avg_e_lat", "max_e_lat")
BRAKE_METRICS = ("max_e_long", "pbd", "collision")
ACCEL_METRICS = ("max_e_long", "tracking_kept")


def _route_pieces() -> list[dict]:
    """The ~1.5 km test route: straights, curves, two right-angle turns, a roundabout."""
    return [
        {"type": "straight", "length_m": 150},
        {"type": "arc", "radius_m": 60, "angle_deg": -35, "transition_m": 15},
        {"type": "straight", "length_m": 150},
        {"type": "intersection", "direction": "right", "approach_m": 30, "exit_m": 30},
        {"type": "straight", "length_m": 140},
        {"type": "s_curve", "radius_m": 80, "angle_deg": 20, "first": "left", "transition_m": 10},
        {"type": "straight", "length_m": 90},
        {"type": "roundabout", "island_radius_m": 9, "ring_width_m": 6.5, "entry_radius_m": 12, "exit_deg": 0,
         "approach_m": 30, "exit_m": 30},
        {"type": "straight", "length_m": 150},
        {"type": "arc", "radius_m": 40, "angle_deg": 90, "transition_m": 12},
        {"type": "straight", "length_m": 110},
        {"type": "intersection", "direction": "left", "approach_m": 30, "exit_m": 30},
        {"type": "straight", "length_m": 110},
        {"type": "arc", "radius_m": 50, "angle_deg": -45, "transition_m": 10},
        {"type": "straight", "length_m": 90},
    ]


def _junction_span(pieces, style: RoadStyle, index: int) -> tuple[float, float]:
    """Arc lengths (m) where the lead enters and leaves the junction of piece ``index``."""
    starts = piece_starts_m(pieces, style)
    p = pieces[index]
    return starts[index] + p["approach_m"], starts[index + 1] - p["exit_m"]


def _route_spec() -> dict:
    style = RoadStyle.from_dict(CAMPUS_ROAD)
    pieces = _route_pieces()
    starts = piece_starts_m(pieces, style)
    j1, j1_out = _junction_span(pieces, style, 3)
    rb_in, rb_out = _junction_span(pieces, style, 7)
    j2, j2_out = _junction_span(pieces, style, 11)
    cruise, turn, a = 5.5, 3.5, 1.2
    items = [PlanItem(cruise, j1 - STOP_LINE_BEFORE_TURN_M, 0, a), PlanItem(0.0, 0, 5.0, a),
             PlanItem(turn, j1_out + 5.0, 0, a), PlanItem(cruise, rb_in - 5.0, 0, a),
             PlanItem(4.0, rb_out + 5.0, 0, a), PlanItem(cruise, j2 - STOP_LINE_BEFORE_TURN_M, 0, a),
             PlanItem(0.0, 0, 5.0, a), PlanItem(turn, j2_out + 5.0, 0, a), PlanItem(cruise, starts[-1], 0, a)]
    lead_start = 15.0
    phases = phases_for_plan(items, lead_start, 4.0)
    profile = SpeedProfile.from_dicts(phases, 4.0)
    duration = math.floor(_time_to_reach(profile, lead_start, starts[-1] - 25.0))
    return {"name": "route", "description": "About 1.5 km of campus roads: straights, curves, two right-angle "
            "intersection turns (right, then left, stopping at the stop line of each) and a roundabout; lead "
            "below 6 m/s, accelerations within 1.5 m/s^2; day.",
            "route": pieces, "road": CAMPUS_ROAD, "lead_phases": phases, "lead_initial_speed_mps": 4.0,
            "lead_start_s_m": lead_start, "ego_initial_speed_mps": 4.0, "duration_s": float(duration),
            "scenery_density": 1.0, "road_users": {"crossing_pedestrians": 4, "passing_pedestrians": 10,
                                                   "passing_cyclists": 6, "oncoming_vehicles": 6},
            "tags": ["paper", "route"], "metrics": list(ROUTE_METRICS)}


def _cruise_spec(name, description, pieces, road, speed, tags, metrics, density=1.0, users=None, **extra) -> dict:
    """A scenario where the lead cruises at one speed over the whole route (minus the margins)."""
    style = RoadStyle.from_dict(road)
    length = piece_starts_m(pieces, style)[-1]
    lead_start = 15.0
    duration = math.floor((length - lead_start - END_MARGIN_M - 5.0) / speed)
    d = {"name": name, "description": description, "route": pieces, "road": road,
         "lead_phases": [{"speed_mps": speed, "accel_mps2": 1.0, "duration_s": float(duration)}],
         "lead_initial_speed_mps": speed, "lead_start_s_m": lead_start, "ego_initial_speed_mps": speed,
         "duration_s": float(duration), "scenery_density": density, "road_users": users or {}, "tags": tags,
         "metrics": list(metrics)}
    d.update(extra)
    return d


def _brake_spec(speed: float) -> dict:
    name = f"brake_{speed:g}"
    cruise_s = 15.0
    phases = [{"speed_mps": speed, "accel_mps2": 1.0, "duration_s": cruise_s},
              {"speed_mps": 0.0, "accel_mps2": 6.0, "duration_s": 8.0}]
    return {"name": name, "description": f"The lead cruises at {speed:g} m/s for {cruise_s:g} s on a straight road, "
            "then brakes to a stop at 6 m/s^2 and stands.",
            "route": [{"type": "straight", "length_m": 220}], "road": CAMPUS_ROAD, "lead_phases": phases,
            "lead_initial_speed_mps": speed, "lead_start_s_m": 20.0, "ego_initial_speed_mps": speed,
            "duration_s": 24.0, "tags": ["paper", "braking"], "metrics": list(BRAKE_METRICS)}


def _accel_spec(kmh_from: float) -> dict:
    name = f"accel_{kmh_from:g}_20"
    v0, v1 = kmh_from / 3.6, 20.0 / 3.6
    hold = 8.0 if v0 > 0 else 5.0
    phases = [{"speed_mps": round(v0, 4), "accel_mps2": 1.0, "duration_s": hold},
              {"speed_mps": round(v1, 4), "accel_mps2": 2.5, "duration_s": 15.0}]
    return {"name": name, "description": f"The lead {'drives at' if v0 > 0 else 'stands at'} {kmh_from:g} km/h for "
            f"{hold:g} s, then accelerates to 20 km/h at 2.5 m/s^2 and holds it.",
            "route": [{"type": "straight", "length_m": 160}, {"type": "arc", "radius_m": 120, "angle_deg": 15},
                      {"type": "straight", "length_m": 60}],
            "road": CAMPUS_ROAD, "lead_phases": phases, "lead_initial_speed_mps": round(v0, 4),
            "lead_start_s_m": 20.0, "ego_initial_speed_mps": round(v0, 4), "duration_s": 24.0,
            "tags": ["paper", "acceleration"], "metrics": list(ACCEL_METRICS)}


def _narrow_spec() -> dict:
    road = {"lanes": 2, "lane_width_m": 3.25, "centre_line": "yellow", "edge_lines": True, "curb": True,
            "sidewalk_m": 2.5}
    pieces = [{"type": "straight", "length_m": 60},
              {"type": "narrow", "length_m": 56, "width_m": 3.4, "offset_m": 0.25, "taper_m": 6},
              {"type": "straight", "length_m": 60}]
    starts = piece_starts_m(pieces, RoadStyle.from_dict(road))
    d = _cruise_spec("narrow", "A street narrowed to 3.4 m (curb extensions); in the narrow part a row of parked "
                     "cars, barriers and cones on the right stands 20 cm from the lead's swept path.",
                     pieces, road, 3.0, ["paper", "narrow"], ("collision", "max_e_lat"))
    d["narrow_obstacles"] = {"start_m": starts[1] + 7.0, "end_m": starts[2] - 7.0, "side": "right",
                             "clearance_m": 0.2, "kinds": ["car", "barrier", "cone"]}
    return d


def _dense_spec() -> dict:
    road = {"lanes": 2, "lane_width_m": 3.5, "centre_line": "yellow", "edge_lines": True, "curb": True,
            "sidewalk_m": 3.0, "bike_lane_m": 2.5}
    pieces = [{"type": "straight", "length_m": 60}, {"type": "arc", "radius_m": 120, "angle_deg": 20},
              {"type": "straight", "length_m": 70}, {"type": "arc", "radius_m": 120, "angle_deg": -20},
              {"type": "straight", "length_m": 55}]
    return _cruise_spec("dense", "A busy urban street with bike lanes: many pedestrians and cyclists cross in front "
                        "of and behind the cars, others walk and ride along both sides, cars come the other way.",
                        pieces, road, 4.0, ["paper", "dense"], ("collision", "avg_e_long", "avg_e_lat"),
                        density=1.4, users={"crossing_pedestrians": 16, "crossing_cyclists": 8,
                                            "passing_pedestrians": 20, "passing_cyclists": 20,
                                            "oncoming_vehicles": 4})


def _paper_suite() -> dict[str, ScenarioSpec]:
    route = _route_spec()
    weather = []
    for name, cond, words in (("route_dusk", {"time_of_day": "dusk"}, "at dusk"),
                              ("route_night", {"time_of_day": "night"}, "at night (street lamps, headlights)"),
                              ("route_rain", {"time_of_day": "day", "rain": 0.7}, "in rain (drops on the lens)")):
        d = copy.deepcopy(route)
        d.update(name=name, conditions=cond, tags=["paper", "route_weather"],
                 description=f"The route scenario {words}.")
        weather.append(d)
    lateral = (LATERAL_METRICS, ["paper", "lateral"])
    specs = [
        route, *weather,
        _cruise_spec("roundabout", "Into a roundabout, three quarters around it counter-clockwise and out (left "
                     "exit), at 4 m/s.",
                     [{"type": "straight", "length_m": 45},
                      {"type": "roundabout", "island_radius_m": 9, "ring_width_m": 6.5, "entry_radius_m": 12,
                       "exit_deg": 90, "approach_m": 20, "exit_m": 20},
                      {"type": "straight", "length_m": 40}], CAMPUS_ROAD, 4.0, lateral[1], lateral[0]),
        _cruise_spec("right_angle", "A right-angle right turn at a crossroads, at 4 m/s.",
                     [{"type": "straight", "length_m": 45},
                      {"type": "intersection", "direction": "right", "radius_m": 10.0, "approach_m": 20,
                       "exit_m": 20},
                      {"type": "straight", "length_m": 40}], CAMPUS_ROAD, 4.0, lateral[1], lateral[0]),
        _cruise_spec("u_turn", "A U-turn (180 degrees to the left around a median) at 3.5 m/s.",
                     [{"type": "straight", "length_m": 50}, {"type": "u_turn", "direction": "left"},
                      {"type": "straight", "length_m": 45}], CAMPUS_ROAD, 3.5, lateral[1], lateral[0]),
        _brake_spec(3.5), _brake_spec(5.0), _accel_spec(10.0), _accel_spec(0.0), _narrow_spec(), _dense_spec(),
    ]
    return {d["name"]: ScenarioSpec.from_dict(d) for d in specs}


SUITE_PAPER: dict[str, ScenarioSpec] = _paper_suite()


def get_scenario(name: str) -> ScenarioSpec:
    """A copy of the suite scenario ``name``, or ``random_<seed>`` for :func:`random_scenario`.

    Raises:
        FisheyeFollowError: listing the known names.
    """
    if name in SUITE_PAPER:
        return copy.deepcopy(SUITE_PAPER[name])
    m = re.fullmatch(r"random_(\d+)", str(name))
    if m:
        return random_scenario(int(m.group(1)))
    raise FisheyeFollowError(f"unknown scenario {name!r}; known: {sorted(SUITE_PAPER)} and random_<seed>")


# ----------------------------------------------------------------------------- random scenarios
def _random_style(rng) -> dict:
    lanes = 2 if rng.random() < 0.75 else 1
    d = {"lanes": lanes, "lane_width_m": round(float(rng.uniform(3.0, 3.8) if lanes == 2 else rng.uniform(3.6, 5.0)), 2)}
    d["centre_line"] = str(rng.choice(["none", "white", "yellow"], p=[0.25, 0.45, 0.30])) if lanes == 2 else "none"
    d["edge_lines"] = bool(rng.random() < 0.6)
    d["curb"] = bool(rng.random() < 0.7)
    if d["curb"]:
        d["sidewalk_m"] = round(float(rng.uniform(1.5, 3.5)), 2) if rng.random() < 0.8 else 0.0
        d["verge_m"] = round(float(rng.uniform(0.5, 3.0)), 2) if rng.random() < 0.3 else 0.0
        d["shoulder_m"] = 0.0
    else:
        d["sidewalk_m"] = round(float(rng.uniform(1.5, 2.5)), 2) if rng.random() < 0.2 else 0.0
        d["verge_m"] = round(float(rng.uniform(0.5, 2.0)), 2) if d["sidewalk_m"] and rng.random() < 0.5 else 0.0
        d["shoulder_m"] = round(float(rng.uniform(0.5, 1.5)), 2) if rng.random() < 0.6 else 0.0
    d["bike_lane_m"] = round(float(rng.uniform(1.5, 2.5)), 2) if lanes == 2 and rng.random() < 0.2 else 0.0
    return d


def _random_piece(rng, style: RoadStyle, heading_dev_deg: float) -> tuple[dict, float]:
    """One random piece and its heading change (deg); turns bend back towards the main direction."""
    o, H, border = style.lead_offset_m, style.half_width_m, style.border_m
    toward = -1.0 if heading_dev_deg > 0 else 1.0  # sign of a turn that reduces the deviation

    def turn_sign(angle):
        if abs(heading_dev_deg + angle) <= 100 and abs(heading_dev_deg - angle) <= 100:
            return 1.0 if rng.random() < 0.5 else -1.0
        return toward

    kinds = ["straight", "arc", "clothoid", "s_curve", "u_turn", "intersection", "roundabout", "narrow"]
    kind = str(rng.choice(kinds, p=[0.16, 0.2, 0.08, 0.1, 0.06, 0.16, 0.12, 0.12]))
    min_r = max(o + H, H - o) + 1.5
    if kind == "straight":
        return {"type": "straight", "length_m": round(float(rng.uniform(20, 120)), 1)}, 0.0
    if kind == "arc":
        angle = float(rng.uniform(15, 90))
        sign = turn_sign(angle)
        r = float(rng.uniform(max(min_r, 12.0), 150.0))
        trans = round(float(rng.uniform(0, min(15.0, 0.5 * r * math.radians(angle)))), 1) if rng.random() < 0.5 else 0.0
        return {"type": "arc", "radius_m": round(r, 1), "angle_deg": round(sign * angle, 1), "transition_m": trans}, \
            sign * round(angle, 1)
    if kind == "clothoid":
        r = float(rng.uniform(max(min_r, 25.0), 120.0))
        length = float(rng.uniform(10, 30))
        angle = math.degrees(length / r)  # two clothoids 0 -> k -> 0 turn by length * k
        sign = turn_sign(angle)
        return {"type": "clothoid", "length_m": round(length, 1), "curvature_end_1pm": round(sign / r, 5),
                "_then": {"type": "clothoid", "length_m": round(length, 1), "curvature_end_1pm": 0.0}}, \
            sign * math.degrees(round(length, 1) * round(1 / r, 5))
    if kind == "s_curve":
        r = float(rng.uniform(max(min_r, 20.0), 120.0))
        return {"type": "s_curve", "radius_m": round(r, 1), "angle_deg": round(float(rng.uniform(10, 45)), 1),
                "first": str(rng.choice(["left", "right"])),
                "transition_m": round(float(rng.uniform(0, 8)), 1)}, 0.0
    if kind == "u_turn":
        r = max(o + H + border + float(rng.uniform(1.0, 4.0)), float(rng.uniform(6.0, 9.0)))
        return {"type": "u_turn", "radius_m": round(r, 2), "direction": "left"}, 180.0
    if kind == "intersection":
        sign = turn_sign(90.0)
        d = {"type": "intersection", "direction": "left" if sign > 0 else "right",
             "corner_radius_m": round(float(rng.uniform(4.0, 10.0)), 1), "approach_m": round(float(rng.uniform(15, 40)), 1),
             "exit_m": round(float(rng.uniform(15, 40)), 1), "layout": str(rng.choice(["cross", "tee"], p=[0.7, 0.3]))}
        return d, 90.0 * sign
    if kind == "roundabout":
        options = [e for e in (-90.0, 0.0, 90.0) if abs(heading_dev_deg + e) <= 100]
        exit_deg = float(rng.choice(options))
        d = {"type": "roundabout", "island_radius_m": round(float(rng.uniform(4.0, 14.0)), 1),
             "ring_width_m": round(float(rng.uniform(style.lane_width_m + 1.5, style.lane_width_m + 4.0)), 1),
             "entry_radius_m": round(float(rng.uniform(8.0, 16.0)), 1), "exit_deg": exit_deg,
             "approach_m": round(float(rng.uniform(15, 40)), 1), "exit_m": round(float(rng.uniform(15, 40)), 1),
             "extra_arms": bool(rng.random() < 0.8)}
        return d, exit_deg
    # narrow: width between what the lead needs and what the road has
    offset = float(rng.uniform(-0.3, 0.3))
    lo = 2.0 * (LEAD_CAR.width_m / 2 + 0.2 + abs(offset))
    hi = min(2 * (H + o - offset), 2 * (H - o + offset))
    if hi < lo + 0.1:
        offset, lo, hi = 0.0, 2.0 * (LEAD_CAR.width_m / 2 + 0.2), 2 * min(H + o, H - o)
    length = float(rng.uniform(25, 80))
    return {"type": "narrow", "length_m": round(length, 1), "width_m": round(float(rng.uniform(lo, hi)), 2),
            "offset_m": round(offset, 2), "taper_m": round(float(rng.uniform(3, min(10, length / 3))), 1)}, 0.0


def _random_route(rng, style: RoadStyle, target_m: float) -> list[dict]:
    pieces = [{"type": "straight", "length_m": round(float(rng.uniform(40, 80)), 1)}]
    dev = 0.0
    while route_length_fast(pieces, style) < target_m:
        piece, turn = _random_piece(rng, style, dev)
        then = piece.pop("_then", None)
        pieces.append(piece)
        if then is not None:
            pieces.append(then)
        dev = dev + turn
        if piece["type"] == "u_turn":
            dev -= 180.0  # a U-turn reverses the main direction
        if piece["type"] != "straight" and rng.random() < 0.7:
            pieces.append({"type": "straight", "length_m": round(float(rng.uniform(20, 80)), 1)})
    pieces.append({"type": "straight", "length_m": 60.0})
    return pieces


def route_length_fast(pieces, style: RoadStyle) -> float:
    return piece_starts_m(pieces, style)[-1]


def plan_speed_phases(s_grid, v_limit, stops, v0: float, accel, decel) -> list[dict]:
    """Speed phases of the fastest drive under a speed limit along the path (a velocity planner).

    Args:
        s_grid: ``(N,)`` equally spaced arc lengths (m), from the lead's start.
        v_limit: ``(N,)`` speed limit at those points (m/s).
        stops: ``[(index, hold_s)]``: grid points where the lead stops and stands ``hold_s``.
        v0: speed at ``s_grid[0]`` (lowered if even braking at ``decel`` could not meet the limits).
        accel, decel: ``(N,)`` or scalar acceleration / deceleration magnitudes (m/s^2) allowed at each
            grid step (an emergency stop is a stretch of larger ``decel``).
    Returns:
        phases for :meth:`SpeedProfile.from_dicts`: forward and backward passes give the speed at every
        grid point; steps with the same acceleration are merged into one phase.
    """
    s_grid = np.asarray(s_grid, np.float64)
    n = len(s_grid)
    ds = float(s_grid[1] - s_grid[0])
    lim = np.asarray(v_limit, np.float64).copy()
    acc = np.broadcast_to(np.asarray(accel, np.float64), (n,))
    dec = np.broadcast_to(np.asarray(decel, np.float64), (n,))
    for k, _ in stops:
        lim[k] = 0.0
    v = np.empty(n)
    v[0] = min(v0, lim[0])
    for k in range(1, n):
        v[k] = min(lim[k], math.sqrt(v[k - 1] ** 2 + 2 * acc[k] * ds))
    for k in range(n - 2, -1, -1):
        v[k] = min(v[k], math.sqrt(v[k + 1] ** 2 + 2 * dec[k] * ds))
    hold_at = dict(stops)
    phases: list[dict] = []
    k = 0
    while k < n - 1:
        a = (v[k + 1] ** 2 - v[k] ** 2) / (2 * ds)
        j = k + 1
        while j < n - 1 and j not in hold_at and abs((v[j + 1] ** 2 - v[j] ** 2) / (2 * ds) - a) < 1e-6:
            j += 1
        if abs(a) < 1e-6:
            dt = (s_grid[j] - s_grid[k]) / max(v[k], 1e-6)
            phases.append({"speed_mps": float(v[j]), "accel_mps2": 1.0, "duration_s": float(dt)})
        else:
            phases.append({"speed_mps": float(v[j]), "accel_mps2": float(abs(a)),
                           "duration_s": float(abs(v[j] - v[k]) / abs(a))})
        if j in hold_at:
            phases.append({"speed_mps": 0.0, "accel_mps2": 1.0, "duration_s": float(hold_at[j])})
        k = j
    return phases


def _random_profile(rng, road: Road, lead_start: float,
                    junction_rng=None) -> tuple[str, list[dict], float, float, list[float]]:
    """(profile kind, speed phases, initial speed, arc length of its key event, arc lengths of its
    stops at junctions): limits from each piece's curvature (2 m/s^2 lateral) plus the events of
    the kind: stops, an emergency stop, a sudden start. With ``junction_rng`` a cruising or stop-and-go lead also stops at the stop line
    of an intersection (each with :data:`JUNCTION_STOP_P`) and then turns: these draws come from
    their own generator, so the rest of the scenario is what it was without them."""
    kind = str(rng.choice(["cruise", "stop_and_go", "emergency_stop", "sudden_accel"], p=[0.3, 0.3, 0.2, 0.2]))
    cruise = float(rng.uniform(3.0, 12.0))
    a, d = float(rng.uniform(0.8, 2.0)), float(rng.uniform(1.0, 2.5))
    end = road.lead_path.length - 20.0
    s = np.arange(lead_start, end, 0.5)
    lim = np.full(len(s), cruise)
    for pc, (s0, s1) in zip(road.pieces, road.piece_ranges):
        kmax = max(max(abs(sg.k0), abs(sg.k1)) for sg in pc.segs)
        if kmax > 1e-6:
            sel = (s >= s0 - 5.0) & (s <= s1 + 5.0)
            lim[sel] = np.minimum(lim[sel], math.sqrt(2.0 / kmax))
    acc, dec = np.full(len(s), a), np.full(len(s), d)
    stops = [(len(s) - 1, 1.0)]  # it stops before the end of the route
    v0 = float(min(cruise, lim[0]) * rng.uniform(0.6, 1.0))
    event_s = lead_start
    if kind == "stop_and_go":
        for x in np.sort(rng.uniform(lead_start + 30.0, end - 30.0, int(rng.integers(2, 5)))):
            stops.append((int(np.searchsorted(s, x)), float(rng.uniform(1.0, 6.0))))
    elif kind == "emergency_stop":
        x = float(rng.uniform(lead_start + 50.0, max(lead_start + 51.0, end - 30.0)))
        k = int(np.searchsorted(s, x))
        stops.append((k, float(rng.uniform(3.0, 8.0))))
        event_s = x
        dec[(s > x - cruise ** 2 / 2.0 - 5.0) & (s <= x)] = float(rng.uniform(4.0, 7.0))
    elif kind == "sudden_accel":
        v0 = 0.0 if rng.random() < 0.5 else float(rng.uniform(1.0, 3.0))
        acc[:] = float(rng.uniform(2.0, 3.0))
        if v0 == 0.0:
            stops.append((0, float(rng.uniform(2.0, 6.0))))
    at = []  # stops at junctions; the other stops within 15 m of one are dropped
    if junction_rng is not None and kind in ("cruise", "stop_and_go"):
        at = _junction_stops(junction_rng, road, s)
    stops = [st for st in stops if all(abs(s[st[0]] - s[k]) > 15.0 for k, _ in at)] + at
    stops.sort()
    phases = plan_speed_phases(s, lim, stops, v0, acc, dec)
    if kind == "sudden_accel" and v0 > 0:  # hold the low speed a while before the sudden acceleration
        phases.insert(0, {"speed_mps": v0, "accel_mps2": 1.0, "duration_s": float(rng.uniform(2.0, 6.0))})
    return kind, phases, (0.0 if stops[0][0] == 0 else v0), event_s, [float(s[k]) for k, _ in at]


def _junction_stops(rng, road: Road, s_grid: np.ndarray) -> list[tuple[int, float]]:
    """``[(grid index, hold_s)]``: stops at the stop lines of the route's intersections, each with
    :data:`JUNCTION_STOP_P`, standing 1-5 s (the route scenario's stop-then-turn, which the other
    profiles never put before a turn). ``s_grid``: the profile's arc lengths (m, equally spaced)."""
    stops = []
    for pc, (s0, _) in zip(road.pieces, road.piece_ranges):
        if pc.kind != "intersection":
            continue
        take, hold = rng.random() < JUNCTION_STOP_P, float(rng.uniform(1.0, 5.0))
        x = s0 + pc.params["approach_m"] - STOP_LINE_BEFORE_TURN_M
        if take and s_grid[0] + 15.0 < x < s_grid[-1] - 15.0:
            stops.append((int(np.searchsorted(s_grid, x)), hold))
    return stops


def random_scenario(seed: int) -> ScenarioSpec:
    """A random training scenario (deterministic in ``seed``): random pieces of every type, road style,
    conditions, speed profile (cruise, stop-and-go, emergency stop, sudden acceleration), scenery
    density and road users."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise FisheyeFollowError(f"random_scenario: seed must be an integer >= 0, got {seed!r}")
    rng = np.random.default_rng([int(seed), 0x5CE7A210])
    for _ in range(20):
        road_d = _random_style(rng)
        style = RoadStyle.from_dict(road_d)
        try:
            pieces = _random_route(rng, style, float(rng.uniform(300.0, 900.0)))
            road = build_road(pieces, style)
        except FisheyeFollowError:
            continue
        if not _self_clear(road):
            continue
        lead_start = 15.0 + float(rng.uniform(0.0, 20.0))
        kind, phases, v0, event_s, junction_stops_m = _random_profile(rng, road, lead_start,
                                                    np.random.default_rng([int(seed), 0x57095]))
        profile = SpeedProfile.from_dicts(phases, v0)
        t_end = _time_to_reach(profile, lead_start, road.lead_path.length - END_MARGIN_M - 5.0)
        t_event = _time_to_reach(profile, lead_start, event_s) + 10.0  # see the event and what follows
        duration = float(round(min(max(float(rng.uniform(30.0, 120.0)), t_event), t_end, profile.duration_s), 1))
        if duration < 10.0:
            continue
        cond = {"time_of_day": str(rng.choice(list(TIMES_OF_DAY), p=[0.55, 0.2, 0.25])),
                "rain": round(float(rng.uniform(0.2, 1.0)), 2) if rng.random() < 0.3 else 0.0,
                "vibration_deg": round(float(rng.uniform(0.1, 0.6)), 3),
                "noise_sigma": round(float(rng.uniform(0.005, 0.03)), 4),
                "exposure_jitter": round(float(rng.uniform(0.0, 0.15)), 3)}
        users = {}
        if rng.random() < 0.6:
            users = {k: int(rng.integers(0, hi)) for k, hi in (("crossing_pedestrians", 10), ("crossing_cyclists", 5),
                                                                ("passing_pedestrians", 12), ("passing_cyclists", 10),
                                                                ("oncoming_vehicles", 5))}
        d = {"name": f"random_{int(seed)}", "description": f"Random training scenario ({kind} profile).",
             "route": pieces, "road": road_d, "lead_phases": phases, "lead_initial_speed_mps": v0,
             "lead_start_s_m": lead_start, "ego_initial_speed_mps": v0, "duration_s": duration,
             "conditions": cond, "scenery_density": round(float(rng.uniform(0.3, 1.8)), 2), "road_users": users,
             "tags": ["random", kind, cond["time_of_day"]] + (["rain"] if cond["rain"] > 0 else [])
             + (["junction_stop"] if any(_time_to_reach(profile, lead_start, x) < duration - 1.0
                                         for x in junction_stops_m) else [])}
        narrow = [(pc, rg) for pc, rg in zip(road.pieces, road.piece_ranges) if pc.kind == "narrow"]
        if narrow and rng.random() < 0.6:
            pc, (s0, s1) = narrow[int(rng.integers(len(narrow)))]
            taper = pc.params["taper_m"]
            if s1 - s0 - 2 * taper > 6.0:
                d["narrow_obstacles"] = {"start_m": round(s0 + taper + 1.0, 2), "end_m": round(s1 - taper - 1.0, 2),
                                         "side": "right" if pc.params["offset_m"] >= 0 else "left",
                                         "clearance_m": round(float(rng.uniform(0.2, 0.6)), 2)}
        try:
            return ScenarioSpec.from_dict(d)
        except FisheyeFollowError:
            continue
    raise FisheyeFollowError(f"random_scenario: could not make a valid scenario for seed {seed}")


def _self_clear(road: Road) -> bool:
    """Whether parts of the route that are far apart along it are also far apart on the ground."""
    st = road.style
    need = 2.0 * (st.half_width_m + st.lead_offset_m + st.border_m) + 1.0
    path = road.lead_path
    s = np.arange(0.0, path.length, 1.0)
    xy = path.interpolate(s)
    d = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=-1) if len(s) < 3000 else None
    if d is None:
        return False
    far = np.abs(s[:, None] - s[None, :]) > max(60.0, 3.0 * need)
    if np.any(d[far] < need):
        return False
    for j in road.junctions:
        reach = j.radius_m + ARM_M + st.half_width_m + st.border_m
        sj = path.project(j.centre_xy)[0]
        away = np.abs(s - sj) > reach + 60.0
        if np.any(np.linalg.norm(xy[away] - j.centre_xy, axis=1) < reach):
            return False
    return True


# ----------------------------------------------------------------------------- worlds
@dataclass
class World:
    """Everything a simulation run needs from a scenario, built from a spec and a seed.

    Attributes:
        name, seed, spec: what it was built from.
        lead_route: the path the lead's rear-axle reference point should follow.
        lead_speed: the lead's planned speed profile; ``lead_start_s`` its start on ``lead_route`` (m).
        ego_start: (x_m, y_m, yaw_rad, v_mps) of the ego's reference point at t = 0.
        ground: the painted ground.
        static_props: shapes of the static props (instance ids from 2 up).
        obstacle_footprints: ground footprints ``(P, 2)`` of the props (convex, counter-clockwise);
            ``obstacle_kinds`` and ``obstacle_ids`` tell what and which prop each one is.
        road_users: the moving road users (instance ids after the props').
        conditions, duration_s, tags: from the spec.
        bounds: (xmin, ymin, xmax, ymax) of the ground, the props and the road users' paths (m).
        road: the road geometry (strips, junctions, lead path samples).
    """

    name: str
    seed: int
    spec: ScenarioSpec
    lead_route: Polyline
    lead_speed: SpeedProfile
    lead_start_s: float
    ego_start: tuple[float, float, float, float]
    ground: GroundLayer
    static_props: Primitives
    obstacle_footprints: list[np.ndarray]
    road_users: list[RoadUser]
    conditions: Conditions
    duration_s: float
    tags: tuple[str, ...]
    bounds: tuple[float, float, float, float]
    road: Road
    obstacle_kinds: list[str] = field(default_factory=list)
    obstacle_ids: list[int] = field(default_factory=list)

    def lead_s_at(self, t_s):
        """The lead's planned arc length on ``lead_route`` at time ``t_s`` (m)."""
        return self.lead_start_s + self.lead_speed.distance_at(t_s)


def world_seed_sequence(name: str, seed: int) -> np.random.SeedSequence:
    """The seed sequence of a world: a pure function of the scenario's name and the seed."""
    return np.random.SeedSequence([int(seed), zlib.crc32(name.encode("utf-8"))])


def build_world(spec: ScenarioSpec | str, seed: int = 0) -> World:
    """Build the world of a scenario (a spec or a suite name) for ``seed``.

    The same spec and seed give the same world, array for array. The route of a suite scenario does
    not depend on the seed; the scenery and road users do.
    """
    if isinstance(spec, str):
        spec = get_scenario(spec)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise FisheyeFollowError(f"scenario {spec.name!r}: seed must be an integer >= 0, got {seed!r}")
    validate(spec)
    x0, y0, yaw_deg = spec.start_pose
    road = build_road(spec.route, spec.road, (x0, y0, math.radians(yaw_deg)), f"scenario {spec.name!r}: route")
    profile = SpeedProfile.from_dicts(spec.lead_phases, spec.lead_initial_speed_mps)
    ground = road.ground_layer()
    rng_scenery, rng_users = (np.random.default_rng(s) for s in world_seed_sequence(spec.name, seed).spawn(2))
    scenery = place_scenery(road, rng_scenery, spec.scenery_density, first_id=2, narrow=spec.narrow_obstacles)
    users = plan_road_users(road, profile, spec.lead_start_s_m, spec.road_users, rng_users, spec.duration_s,
                            first_id=scenery.next_id, lights_on=spec.conditions.time_of_day != "day",
                            obstacles=scenery.footprints)
    s_ego = spec.lead_start_s_m - spec.ego_ref_offset_m()
    ex, ey = road.lead_path.interpolate(s_ego)
    ego_start = (float(ex), float(ey), float(road.lead_path.heading_at(s_ego)), float(spec.ego_initial_speed_mps))
    return World(name=spec.name, seed=int(seed), spec=spec, lead_route=road.lead_path, lead_speed=profile,
                 lead_start_s=float(spec.lead_start_s_m), ego_start=ego_start, ground=ground,
                 static_props=scenery.primitives, obstacle_footprints=scenery.footprints, road_users=users,
                 conditions=spec.conditions, duration_s=float(spec.duration_s), tags=tuple(spec.tags),
                 bounds=_bounds(ground, scenery.footprints + [u.path.xy for u in users]), road=road,
                 obstacle_kinds=scenery.kinds,
                 obstacle_ids=scenery.ids)


def _bounds(ground: GroundLayer, footprints) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax) of the ground and of point sets ``(P, 2)`` (props, road user paths)."""
    xmin, ymin, xmax, ymax = ground_bounds(ground)
    if footprints:
        allp = np.concatenate(footprints)
        xmin, ymin = min(xmin, float(allp[:, 0].min())), min(ymin, float(allp[:, 1].min()))
        xmax, ymax = max(xmax, float(allp[:, 0].max())), max(ymax, float(allp[:, 1].max()))
    return xmin, ymin, xmax, ymax


def plot_world_topdown(world: World, path_png, **kwargs) -> None:
    """Top-down PNG of a world (see :func:`fisheye_follow.sim.topdown.plot_world_topdown`)."""
    from .topdown import plot_world_topdown as _plot

    _plot(world, path_png, **kwargs)
