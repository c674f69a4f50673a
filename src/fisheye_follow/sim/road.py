"""Roads built from pieces: the lane centreline the lead drives and the ground it is painted on.

A route is a list of piece specs (plain dicts) chained from a start pose by integrating curvature.
Angles are in degrees in the specs; curvature is positive to the left (counter-clockwise)::

    {"type": "straight", "length_m": 50}
    {"type": "arc", "radius_m": 20, "angle_deg": 90, "transition_m": 0}   # angle > 0 left, < 0 right
    {"type": "clothoid", "length_m": 20, "curvature_end_1pm": 0.05}        # linear curvature change
    {"type": "s_curve", "radius_m": 30, "angle_deg": 30, "first": "left", "transition_m": 0}
    {"type": "u_turn", "radius_m": 9, "direction": "left"}
    {"type": "intersection", "direction": "right", "radius_m": 8.75, "corner_radius_m": 7,
     "approach_m": 20, "exit_m": 20, "layout": "cross"}                     # right-angle turn
    {"type": "roundabout", "island_radius_m": 8, "ring_width_m": 6.5, "entry_radius_m": 12,
     "exit_deg": 0, "approach_m": 20, "exit_m": 20, "extra_arms": True}
    {"type": "narrow", "length_m": 40, "width_m": 3.4, "offset_m": 0, "taper_m": 6}

Only ``type`` and the piece's main sizes are required; see :data:`PIECE_KEYS` and the defaults in
the parsers. Right-hand traffic: the lead drives in the right lane of a two-lane road (in the middle
of a one-lane road) and goes counter-clockwise around roundabouts.

The result, :class:`Road`, has the lead's path (a :class:`Polyline` sampled every
:data:`SAMPLE_STEP_M`), the road strips (a road axis with left/right half-widths), the junctions
(intersections, roundabouts), and builds the :class:`GroundLayer` of it all. Ground polygons are
painted in layers (dirt shoulders, sidewalks, grass verges, curbs, asphalt, islands, painted
marks), so that at junctions the asphalt of one road covers the sidewalks and curbs of the other
and the curb lines stay only where asphalt meets something else.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import cv2
import numpy as np
from matplotlib.path import Path as MplPath

from ..errors import FisheyeFollowError
from .path import Polyline, wrap_angle
from .scene_types import GroundLayer, Material

#: Spacing of the lead path samples (m).
SAMPLE_STEP_M = 0.2
#: Width of a curb strip (m).
CURB_M = 0.2
#: Painted lines: width (m), and distance of an edge line's centre from the asphalt edge (m).
LINE_W_M = 0.15
EDGE_LINE_INSET_M = 0.3
#: Dash pattern of the centre line (on, off) in metres.
CENTRE_DASH = (3.0, 6.0)
#: Ground polygons are split into chunks of about this length of road (m).
CHUNK_M = 50.0
#: Painted lines are split into chunks of this length (a multiple of the dash period, so dashes run on).
LINE_CHUNK_M = 45.0
#: Straight road drawn before the route's start and after its end (m).
LEAD_IN_M = 40.0
#: Length of the side arms of intersections and roundabouts beyond the junction (m).
ARM_M = 30.0
#: Smallest radius the lead's rear axle can follow (m).
MIN_TURN_RADIUS_M = 4.5
#: Half width of the lead car (m), for the clearance checks of the geometry.
LEAD_HALF_WIDTH_M = 0.95

PIECE_TYPES = ("straight", "arc", "clothoid", "s_curve", "u_turn", "intersection", "roundabout", "narrow")
PIECE_KEYS = {
    "straight": ("length_m",),
    "arc": ("radius_m", "angle_deg", "transition_m"),
    "clothoid": ("length_m", "curvature_end_1pm", "curvature_start_1pm"),
    "s_curve": ("radius_m", "angle_deg", "first", "transition_m"),
    "u_turn": ("radius_m", "direction"),
    "intersection": ("direction", "radius_m", "corner_radius_m", "approach_m", "exit_m", "layout"),
    "roundabout": ("island_radius_m", "ring_width_m", "entry_radius_m", "exit_deg", "approach_m", "exit_m",
                   "corner_radius_m", "extra_arms"),
    "narrow": ("length_m", "width_m", "offset_m", "taper_m"),
}
#: Piece kinds whose lead path is a lane of one road (the road axis is the lane offset sideways).
ON_ROAD_KINDS = ("straight", "arc", "clothoid", "s_curve", "u_turn", "narrow")


# ----------------------------------------------------------------------------- validation helpers
def _fail(where: str, msg: str):
    raise FisheyeFollowError(f"{where}: {msg}")


def _check_keys(d, allowed, where: str) -> None:
    if not isinstance(d, dict):
        _fail(where, f"must be a dict, got {type(d).__name__}")
    unknown = sorted(set(d) - set(allowed))
    if unknown:
        _fail(where, f"unknown keys {unknown}; allowed: {sorted(allowed)}")


def _number(d: dict, key: str, where: str, default=None, lo=None, hi=None, lo_open=False) -> float:
    """``d[key]`` as a float within [lo, hi] (``(lo, hi]`` if ``lo_open``), or ``default``."""
    if key not in d or d[key] is None:
        if default is None:
            _fail(where, f"'{key}' is required")
        return float(default)
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(v):
        _fail(where, f"'{key}' must be a finite number, got {v!r}")
    v = float(v)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        _fail(where, f"'{key}' must be {'>' if lo_open else '>='} {lo:g}, got {v:g}")
    if hi is not None and v > hi:
        _fail(where, f"'{key}' must be <= {hi:g}, got {v:g}")
    return v


def _choice(d: dict, key: str, options, where: str, default=None):
    v = d.get(key, default)
    if v is None:
        _fail(where, f"'{key}' is required (one of {list(options)})")
    if v not in options:
        _fail(where, f"'{key}' must be one of {list(options)}, got {v!r}")
    return v


def _flag(d: dict, key: str, where: str, default: bool) -> bool:
    v = d.get(key, default)
    if not isinstance(v, (bool, np.bool_)):
        _fail(where, f"'{key}' must be true or false, got {v!r}")
    return bool(v)


# ----------------------------------------------------------------------------- road style
@dataclass(frozen=True)
class RoadStyle:
    """Cross-section of the road (the same along the whole route).

    Attributes:
        lanes: 1 (the lead drives in the middle) or 2 (one per direction, the lead in the right one).
        lane_width_m: width of one lane (m).
        centre_line: "none", "white" or "yellow" dashed centre line (two-lane roads only).
        edge_lines: solid white lines along both asphalt edges.
        curb: raised curb strips (:data:`CURB_M` wide) along the asphalt.
        sidewalk_m: width of the sidewalks on both sides (0 = none).
        verge_m: grass between the curb and the sidewalk (m).
        shoulder_m: dirt shoulder beside the asphalt, for roads without curb (m).
        bike_lane_m: a non-motorised lane on each side of the carriageway (0 = none), separated by a
            solid line when the road has edge lines.
    """

    lanes: int = 2
    lane_width_m: float = 3.5
    centre_line: str = "white"
    edge_lines: bool = True
    curb: bool = True
    sidewalk_m: float = 2.0
    verge_m: float = 0.0
    shoulder_m: float = 0.0
    bike_lane_m: float = 0.0

    @staticmethod
    def from_dict(d: dict | None, where: str = "road") -> "RoadStyle":
        d = {} if d is None else d
        _check_keys(d, RoadStyle.__dataclass_fields__.keys(), where)
        lanes = d.get("lanes", 2)
        if lanes not in (1, 2) or isinstance(lanes, bool):
            _fail(where, f"'lanes' must be 1 or 2, got {lanes!r}")
        style = RoadStyle(
            lanes=int(lanes),
            lane_width_m=_number(d, "lane_width_m", where, 3.5, 2.5, 6.0),
            centre_line=_choice(d, "centre_line", ("none", "white", "yellow"), where, "white" if lanes == 2 else "none"),
            edge_lines=_flag(d, "edge_lines", where, True),
            curb=_flag(d, "curb", where, True),
            sidewalk_m=_number(d, "sidewalk_m", where, 2.0, 0.0, 6.0),
            verge_m=_number(d, "verge_m", where, 0.0, 0.0, 10.0),
            shoulder_m=_number(d, "shoulder_m", where, 0.0, 0.0, 3.0),
            bike_lane_m=_number(d, "bike_lane_m", where, 0.0, 0.0, 3.5),
        )
        if style.lanes == 1 and style.centre_line != "none":
            _fail(where, "'centre_line' must be 'none' on a one-lane road (lanes=1)")
        if style.curb and style.shoulder_m > 0:
            _fail(where, "'shoulder_m' is for roads without curb: set curb=false or shoulder_m=0")
        if 0 < style.bike_lane_m < 1.2:
            _fail(where, f"'bike_lane_m' must be 0 (none) or >= 1.2, got {style.bike_lane_m:g}")
        return style

    def to_dict(self) -> dict:
        return asdict(self)

    @property
    def carriageway_m(self) -> float:
        """Width of the motor lanes (m)."""
        return self.lanes * self.lane_width_m

    @property
    def half_width_m(self) -> float:
        """Half width of the asphalt from the road axis, bike lanes included (m)."""
        return 0.5 * self.carriageway_m + self.bike_lane_m

    @property
    def lead_offset_m(self) -> float:
        """Distance of the road axis to the left of the lead's lane centre (m)."""
        return 0.5 * self.lane_width_m if self.lanes == 2 else 0.0

    @property
    def has_markings(self) -> bool:
        return self.edge_lines or self.centre_line != "none"

    @property
    def border_m(self) -> float:
        """Width of what lies beyond the asphalt edge: curb, verge, sidewalk, shoulder (m)."""
        return (CURB_M if self.curb else 0.0) + self.verge_m + self.sidewalk_m + self.shoulder_m


# ----------------------------------------------------------------------------- pieces
@dataclass(frozen=True)
class CurvSeg:
    """A run of the lead path whose curvature changes linearly from ``k0`` to ``k1`` (1/m)."""

    length_m: float
    k0: float
    k1: float
    junction: bool = False  # inside an intersection or roundabout (not in a lane of a road strip)


@dataclass(frozen=True)
class Piece:
    """One parsed piece: its kind, validated parameters and curvature segments."""

    index: int
    kind: str
    params: dict
    segs: tuple[CurvSeg, ...]

    @property
    def length_m(self) -> float:
        return float(sum(s.length_m for s in self.segs))


def _inner_edge_check(radius: float, left: bool, style: RoadStyle, where: str) -> None:
    """The road's inner edge must stay clear of the curve centre (else the road would fold)."""
    o, half = style.lead_offset_m, style.half_width_m
    inner = radius - (o + half) if left else radius - (half - o)
    need = (o + half if left else half - o) + 1.0
    if radius < MIN_TURN_RADIUS_M:
        _fail(where, f"radius_m must be >= {MIN_TURN_RADIUS_M} (the lead's smallest turn), got {radius:g}")
    if inner < 1.0:
        _fail(where, f"radius_m {radius:g} is too small for this road: its inner edge would be {inner:.2f} m "
                     f"from the curve centre; use radius_m >= {need:.2f}")


def _arc_segs(radius: float, angle: float, transition: float, sign: float) -> list[CurvSeg]:
    """Curvature segments of an arc of ``angle`` (rad, > 0) with clothoid transitions from/to 0."""
    k = sign / radius
    arc_len = radius * angle - transition
    segs = []
    if transition > 0:
        segs.append(CurvSeg(transition, 0.0, k))
    if arc_len > 1e-9:
        segs.append(CurvSeg(arc_len, k, k))
    if transition > 0:
        segs.append(CurvSeg(transition, k, 0.0))
    return segs


def _parse_straight(d, style, where, k_prev):
    length = _number(d, "length_m", where, None, 0.0, 20000.0, lo_open=True)
    return {"length_m": length}, [CurvSeg(length, 0.0, 0.0)]


def _parse_arc(d, style, where, k_prev):
    radius = _number(d, "radius_m", where, None, 0.0, 100000.0, lo_open=True)
    angle_deg = _number(d, "angle_deg", where, None, -360.0, 360.0)
    if angle_deg == 0:
        _fail(where, "'angle_deg' must not be 0 (positive turns left, negative right)")
    transition = _number(d, "transition_m", where, 0.0, 0.0, 1000.0)
    _inner_edge_check(radius, angle_deg > 0, style, where)
    if transition > radius * math.radians(abs(angle_deg)):
        _fail(where, f"'transition_m' {transition:g} is too long: two transitions of it turn more than "
                     f"{abs(angle_deg):g} deg at radius {radius:g}; use <= {radius * math.radians(abs(angle_deg)):.1f}")
    params = {"radius_m": radius, "angle_deg": angle_deg, "transition_m": transition}
    return params, _arc_segs(radius, math.radians(abs(angle_deg)), transition, math.copysign(1.0, angle_deg))


def _parse_clothoid(d, style, where, k_prev):
    length = _number(d, "length_m", where, None, 0.0, 5000.0, lo_open=True)
    kmax = 1.0 / MIN_TURN_RADIUS_M
    k0 = _number(d, "curvature_start_1pm", where, k_prev, -kmax, kmax)
    k1 = _number(d, "curvature_end_1pm", where, None, -kmax, kmax)
    for k in (k0, k1):
        if abs(k) > 1e-9:
            _inner_edge_check(1.0 / abs(k), k > 0, style, where)
    return {"length_m": length, "curvature_start_1pm": k0, "curvature_end_1pm": k1}, [CurvSeg(length, k0, k1)]


def _parse_s_curve(d, style, where, k_prev):
    radius = _number(d, "radius_m", where, None, 0.0, 100000.0, lo_open=True)
    angle_deg = _number(d, "angle_deg", where, None, 0.0, 150.0, lo_open=True)
    first = _choice(d, "first", ("left", "right"), where, "left")
    transition = _number(d, "transition_m", where, 0.0, 0.0, 1000.0)
    for left in (True, False):
        _inner_edge_check(radius, left, style, where)
    angle = math.radians(angle_deg)
    if transition > radius * angle:
        _fail(where, f"'transition_m' {transition:g} is too long for angle_deg {angle_deg:g} at radius {radius:g}")
    sign = 1.0 if first == "left" else -1.0
    segs = _arc_segs(radius, angle, transition, sign) + _arc_segs(radius, angle, transition, -sign)
    return {"radius_m": radius, "angle_deg": angle_deg, "first": first, "transition_m": transition}, segs


def _parse_u_turn(d, style, where, k_prev):
    direction = _choice(d, "direction", ("left", "right"), where, "left")
    o, half = style.lead_offset_m, style.half_width_m
    inner = o + half if direction == "left" else half - o
    # default: the two legs' road edges (and sidewalks) keep a 1 m grass median between them
    default_r = inner + style.border_m + 1.0
    radius = _number(d, "radius_m", where, max(default_r, MIN_TURN_RADIUS_M + 2.0), 0.0, 1000.0, lo_open=True)
    _inner_edge_check(radius, direction == "left", style, where)
    sign = 1.0 if direction == "left" else -1.0
    return {"radius_m": radius, "direction": direction}, [CurvSeg(math.pi * radius, sign / radius, sign / radius)]


def _intersection_radii(d, style, where, direction):
    """(lead turn radius, kerb corner radius) of an intersection turn."""
    o, half = style.lead_offset_m, style.half_width_m
    corner = _number(d, "corner_radius_m", where, 7.0, 1.5, 30.0)
    if direction == "right":
        # concentric with the kerb fillet: the lead's lane centre keeps its distance to the kerb
        default_r = half - o + corner
        radius = _number(d, "radius_m", where, default_r, 0.0, 200.0, lo_open=True)
        if abs(radius - default_r) > 1e-6 and "corner_radius_m" in d:
            _fail(where, f"give radius_m or corner_radius_m, not both (a right turn follows the kerb: "
                         f"radius_m = corner_radius_m + {half - o:.2f})")
        corner = radius - (half - o)
        if corner < 1.5:
            _fail(where, f"radius_m {radius:g} is too small for a right turn on this road; use >= {half - o + 1.5:.2f}")
    else:
        default_r = o + half + corner
        radius = _number(d, "radius_m", where, default_r, 0.0, 200.0, lo_open=True)
        if radius < o + half + 1.0:
            _fail(where, f"radius_m {radius:g} is too small for a left turn across this road; "
                         f"use >= {o + half + 1.0:.2f}")
    if radius < MIN_TURN_RADIUS_M:
        _fail(where, f"radius_m must be >= {MIN_TURN_RADIUS_M}, got {radius:g}")
    return radius, corner


def _parse_intersection(d, style, where, k_prev):
    direction = _choice(d, "direction", ("left", "right"), where)
    radius, corner = _intersection_radii(d, style, where, direction)
    approach = _number(d, "approach_m", where, 20.0, 0.0, 5000.0)
    exit_m = _number(d, "exit_m", where, 20.0, 0.0, 5000.0)
    layout = _choice(d, "layout", ("cross", "tee"), where, "cross")
    sign = 1.0 if direction == "left" else -1.0
    segs = [CurvSeg(approach, 0.0, 0.0), CurvSeg(0.5 * math.pi * radius, sign / radius, sign / radius, True),
            CurvSeg(exit_m, 0.0, 0.0)]
    params = {"direction": direction, "radius_m": radius, "corner_radius_m": corner, "approach_m": approach,
              "exit_m": exit_m, "layout": layout}
    return params, [s for s in segs if s.length_m > 0]


@dataclass(frozen=True)
class RoundaboutShape:
    """Derived sizes of a roundabout (m, rad), in the entry frame (centre at the origin)."""

    island_r: float  # central island radius
    outer_r: float  # outer edge of the circulating asphalt
    lane_r: float  # radius the lead circulates on
    entry_r: float  # radius of the lead's entry and exit curves (turning right)
    fillet_x: float  # distance from the centre, along the arm, where the entry curve starts
    alpha: float  # angle between an arm and the point where the lead joins/leaves the ring
    sweep: float  # angle the lead travels around the ring (counter-clockwise)


def _roundabout_shape(p: dict, style: RoadStyle, where: str) -> RoundaboutShape:
    o = style.lead_offset_m
    island, ring_w, r = p["island_radius_m"], p["ring_width_m"], p["entry_radius_m"]
    lane_r = island + 0.5 * ring_w
    fx = math.sqrt((lane_r + r) ** 2 - (o + r) ** 2)
    alpha = math.atan2(o + r, fx)
    arm_gap = (math.radians(p["exit_deg"]) - math.pi) % (2 * math.pi)  # exit arm, counter-clockwise from entry
    if arm_gap < 1e-9:
        arm_gap = 2 * math.pi  # back out of the entry arm
    sweep = arm_gap - 2 * alpha
    if sweep < math.radians(5.0):
        _fail(where, f"exit_deg {p['exit_deg']:g} is too close to the entry for these radii (the lead would "
                     f"travel {math.degrees(sweep):.1f} deg around the ring); turn further or use a smaller "
                     "entry_radius_m")
    return RoundaboutShape(island, island + ring_w, lane_r, r, fx, alpha, sweep)



def _parse_roundabout(d, style, where, k_prev):
    p = {
        "island_radius_m": _number(d, "island_radius_m", where, 8.0, 2.0, 60.0),
        "ring_width_m": _number(d, "ring_width_m", where, max(6.5, style.lane_width_m + 2.5), 0.0, 20.0),
        "entry_radius_m": _number(d, "entry_radius_m", where, 12.0, MIN_TURN_RADIUS_M, 100.0),
        "exit_deg": _number(d, "exit_deg", where, 0.0, -180.0, 180.0),
        "approach_m": _number(d, "approach_m", where, 20.0, 0.0, 5000.0),
        "exit_m": _number(d, "exit_m", where, 20.0, 0.0, 5000.0),
        "corner_radius_m": _number(d, "corner_radius_m", where, 6.0, 1.0, 40.0),
        "extra_arms": _flag(d, "extra_arms", where, True),
    }
    if p["ring_width_m"] < style.lane_width_m + 1.0:
        _fail(where, f"'ring_width_m' must be >= lane_width_m + 1 = {style.lane_width_m + 1.0:g}, "
                     f"got {p['ring_width_m']:g}")
    if p["exit_deg"] == -180.0:
        p["exit_deg"] = 180.0
    if style.lanes == 1 and abs(p["exit_deg"]) == 180.0:
        _fail(where, "exit_deg 180 (back the way it came) needs a two-lane road")
    if p["island_radius_m"] + 0.5 * p["ring_width_m"] < MIN_TURN_RADIUS_M + 1.0:
        _fail(where, "the circulating lane is too tight: island_radius_m + ring_width_m / 2 must be >= "
                     f"{MIN_TURN_RADIUS_M + 1.0:g}")
    shape = _roundabout_shape(p, style, where)
    beta = 0.5 * math.pi - shape.alpha
    r, R = shape.entry_r, shape.lane_r
    segs = [CurvSeg(p["approach_m"], 0.0, 0.0),
            CurvSeg(r * beta, -1.0 / r, -1.0 / r, True),
            CurvSeg(R * shape.sweep, 1.0 / R, 1.0 / R, True),
            CurvSeg(r * beta, -1.0 / r, -1.0 / r, True),
            CurvSeg(p["exit_m"], 0.0, 0.0)]
    return p, [s for s in segs if s.length_m > 0]


def _parse_narrow(d, style, where, k_prev):
    length = _number(d, "length_m", where, None, 0.0, 5000.0, lo_open=True)
    width = _number(d, "width_m", where, None, 0.0, 100.0, lo_open=True)
    offset = _number(d, "offset_m", where, 0.0, -10.0, 10.0)
    taper = _number(d, "taper_m", where, min(6.0, length / 3.0), 0.5, 1000.0)
    o, half = style.lead_offset_m, style.half_width_m
    clearance = 0.5 * width - abs(offset) - LEAD_HALF_WIDTH_M
    if clearance < 0.15:
        _fail(where, f"the lead would not fit: width_m / 2 - |offset_m| - {LEAD_HALF_WIDTH_M} = {clearance:.2f} m "
                     "of asphalt beside it; need >= 0.15")
    left, right = offset + 0.5 * width - o, 0.5 * width - offset + o  # half-widths about the road axis
    if left > half + 1e-9 or right > half + 1e-9:
        _fail(where, f"width_m {width:g} with offset_m {offset:g} is wider than the road on one side "
                     f"(half-widths {left:.2f}/{right:.2f} m, road {half:.2f} m): a narrowing must narrow")
    if length < 2 * taper:
        _fail(where, f"'length_m' {length:g} must be at least twice 'taper_m' {taper:g}")
    return {"length_m": length, "width_m": width, "offset_m": offset, "taper_m": taper}, [CurvSeg(length, 0.0, 0.0)]


_PARSERS = {"straight": _parse_straight, "arc": _parse_arc, "clothoid": _parse_clothoid, "s_curve": _parse_s_curve,
            "u_turn": _parse_u_turn, "intersection": _parse_intersection, "roundabout": _parse_roundabout,
            "narrow": _parse_narrow}


def parse_route(pieces, style: RoadStyle, where: str = "route") -> list[Piece]:
    """Validate piece specs and turn them into curvature segments.

    Raises:
        FisheyeFollowError: naming ``where[index] (type)`` and the bad field.
    """
    if not isinstance(pieces, (list, tuple)) or len(pieces) == 0:
        _fail(where, "must be a non-empty list of piece dicts")
    out: list[Piece] = []
    k_prev = 0.0
    for i, d in enumerate(pieces):
        w = f"{where}[{i}]"
        if not isinstance(d, dict):
            _fail(w, f"must be a dict, got {type(d).__name__}")
        kind = d.get("type")
        if kind not in _PARSERS:
            _fail(w, f"'type' must be one of {list(PIECE_TYPES)}, got {kind!r}")
        w = f"{w} ({kind})"
        _check_keys(d, ("type",) + PIECE_KEYS[kind], w)
        params, segs = _PARSERS[kind](d, style, w, k_prev)
        out.append(Piece(i, kind, params, tuple(segs)))
        k_prev = segs[-1].k1
    return out


def route_length_m(pieces, style: RoadStyle) -> float:
    """Length of the lead's path along a route (m), without building any geometry."""
    return float(sum(p.length_m for p in parse_route(pieces, style)))


def piece_starts_m(pieces, style: RoadStyle) -> list[float]:
    """Arc length (m) at which each piece starts along the lead's path, plus the total at the end."""
    return [0.0] + np.cumsum([p.length_m for p in parse_route(pieces, style)]).tolist()


# ----------------------------------------------------------------------------- integration
@dataclass
class _Samples:
    xy: np.ndarray  # (K, 2)
    heading: np.ndarray  # (K,)
    kappa: np.ndarray  # (K,)
    seg: np.ndarray  # (K,) global segment index of the sample (a boundary belongs to the segment it ends)


def _integrate(segs: list[CurvSeg], x0: float, y0: float, h0: float, step: float) -> _Samples:
    """Chain curvature segments from a pose: samples every <= ``step`` m on the exact curve.

    Each sub-step advances along its chord: direction = heading at the sub-step's middle, length =
    the chord of an arc with the middle curvature (exact for arcs, second order for clothoids).
    """
    xs, ys, hs, ks, idx = [np.array([x0])], [np.array([y0])], [np.array([h0])], [np.array([segs[0].k0])], [np.array([0])]
    x, y, h = x0, y0, h0
    for i, seg in enumerate(segs):
        n = max(1, math.ceil(seg.length_m / step - 1e-9))
        ds = seg.length_m / n
        dk = (seg.k1 - seg.k0) / seg.length_m
        u = np.arange(1, n + 1) * ds
        um = u - 0.5 * ds
        hm = h + seg.k0 * um + 0.5 * dk * um * um
        km = seg.k0 + dk * um
        chord = ds * np.sinc(km * ds / (2 * np.pi))
        xs.append(x + np.cumsum(chord * np.cos(hm)))
        ys.append(y + np.cumsum(chord * np.sin(hm)))
        hs.append(h + seg.k0 * u + 0.5 * dk * u * u)
        ks.append(seg.k0 + dk * u)
        idx.append(np.full(n, i))
        x, y, h = xs[-1][-1], ys[-1][-1], hs[-1][-1]
    return _Samples(np.stack([np.concatenate(xs), np.concatenate(ys)], 1), np.concatenate(hs), np.concatenate(ks),
                    np.concatenate(idx))


# ----------------------------------------------------------------------------- geometry types
@dataclass
class RoadStrip:
    """A stretch of road: its axis and the asphalt half-widths either side of it.

    Attributes:
        axis_xy: ``(K, 2)`` axis points (m), about :data:`SAMPLE_STEP_M` apart.
        normal: ``(K, 2)`` unit normals pointing left of the axis direction.
        s: ``(K,)`` arc length along the axis (m).
        left_half, right_half: ``(K,)`` asphalt half-widths (m) left and right of the axis.
        kappa: ``(K,)`` curvature of the axis (1/m), used to keep offsets on the inside of tight curves
            from folding over.
        lead_s: ``(K,)`` arc length on the lead path of the lane point beside each axis point (m),
            NaN on the straight extensions through junctions and beyond the route's ends.
    """

    axis_xy: np.ndarray
    normal: np.ndarray
    s: np.ndarray
    left_half: np.ndarray
    right_half: np.ndarray
    kappa: np.ndarray
    lead_s: np.ndarray

    def offset_xy(self, lateral) -> np.ndarray:
        """Points ``(K, 2)`` at ``lateral`` (m, scalar or ``(K,)``, + left) from the axis, clamped
        on the inside of curves so that offsets never pass the curve centre."""
        lat = np.broadcast_to(np.asarray(lateral, np.float64), self.s.shape)
        return self.axis_xy + self._clamp(lat)[:, None] * self.normal

    def _clamp(self, lat: np.ndarray) -> np.ndarray:
        k = self.kappa
        with np.errstate(divide="ignore"):
            limit = np.where(np.abs(k) > 1e-9, 1.0 / np.maximum(np.abs(k), 1e-9) - 0.2, np.inf)
        inner = np.sign(lat) == np.sign(k)
        return np.where(inner & (np.abs(lat) > limit), np.sign(lat) * limit, lat)


@dataclass
class _Layers:
    """Ground polygons per painting layer, and painted lines."""

    dirt: list = field(default_factory=list)
    sidewalk: list = field(default_factory=list)
    grass: list = field(default_factory=list)
    curb: list = field(default_factory=list)
    asphalt: list = field(default_factory=list)
    top: list = field(default_factory=list)  # (polygon, Material): islands, painted areas
    lines: list = field(default_factory=list)

    def add(self, other: "_Layers") -> None:
        for name in self.__dataclass_fields__:
            getattr(self, name).extend(getattr(other, name))

    def ground(self) -> GroundLayer:
        polys = [(p, Material.DIRT) for p in self.dirt] + [(p, Material.SIDEWALK) for p in self.sidewalk]
        polys += [(p, Material.GRASS) for p in self.grass] + [(p, Material.CURB) for p in self.curb]
        polys += [(p, Material.ASPHALT) for p in self.asphalt] + list(self.top)
        return GroundLayer(polygons=polys, lines=list(self.lines))


@dataclass
class Junction:
    """An intersection or a roundabout.

    Attributes:
        kind: "intersection" or "roundabout".
        centre_xy: ``(2,)`` centre (m).
        radius_m: radius of the junction area around the centre (m): lane markings stop there, and
            road users and the scenery treat it as the junction.
        piece_index: the route piece it belongs to.
        island_radius_m: radius of a roundabout's central island (0 for intersections).
        layers: its ground polygons and painted marks.
    """

    kind: str
    centre_xy: np.ndarray
    radius_m: float
    piece_index: int
    island_radius_m: float = 0.0
    layers: _Layers = field(default_factory=_Layers)


@dataclass
class Road:
    """A built route: the lead's path and the road around it.

    Attributes:
        style: the road's cross-section.
        pieces: the parsed pieces.
        lead_path: lane centreline the lead's reference point should follow, sampled every
            <= :data:`SAMPLE_STEP_M` m.
        lead_heading, lead_kappa: ``(K,)`` exact heading (rad) and curvature (1/m) at its samples.
        lead_piece: ``(K,)`` index of the piece of each sample.
        lead_junction: ``(K,)`` True where the lead is inside a junction (not in a road lane).
        lead_left_m, lead_right_m: ``(K,)`` distance (m) from the lead path to the left and right
            asphalt edges of its road (NaN inside junctions).
        piece_ranges: ``(s_start, s_end)`` of each piece on the lead path (m).
        strips: the road strips.
        junctions: the junctions.
    """

    style: RoadStyle
    pieces: list[Piece]
    lead_path: Polyline
    lead_heading: np.ndarray
    lead_kappa: np.ndarray
    lead_piece: np.ndarray
    lead_junction: np.ndarray
    lead_left_m: np.ndarray
    lead_right_m: np.ndarray
    piece_ranges: list[tuple[float, float]]
    strips: list[RoadStrip]
    junctions: list[Junction]

    def ground_layer(self) -> GroundLayer:
        """The painted ground of the whole road (polygons in layer order, then lines)."""
        layers = _Layers()
        for strip in self.strips:
            layers.add(_strip_layers(strip, self.style, self.junctions))
        for j in self.junctions:
            layers.add(j.layers)
        return layers.ground()

    def in_junction(self, points_xy) -> np.ndarray:
        """``(N,)`` True for points inside a junction area."""
        p = np.asarray(points_xy, np.float64).reshape(-1, 2)
        out = np.zeros(len(p), bool)
        for j in self.junctions:
            out |= np.linalg.norm(p - j.centre_xy, axis=1) < j.radius_m
        return out


# ----------------------------------------------------------------------------- small geometry helpers
def _unit(angle: float) -> np.ndarray:
    return np.array([math.cos(angle), math.sin(angle)])


def _left(v: np.ndarray) -> np.ndarray:
    return np.array([-v[1], v[0]])


def _arc_points(centre, radius: float, a0: float, a1: float, step_m: float = 0.5) -> np.ndarray:
    """Points ``(N, 2)`` on a circle from angle ``a0`` to ``a1`` (rad, either direction)."""
    n = max(2, int(math.ceil(abs(a1 - a0) * max(radius, 0.1) / step_m)) + 1)
    a = np.linspace(a0, a1, n)
    return np.asarray(centre, np.float64)[None] + radius * np.stack([np.cos(a), np.sin(a)], 1)


def _disc(centre, radius: float, step_m: float = 0.5) -> np.ndarray:
    n = max(24, int(math.ceil(2 * math.pi * radius / step_m)))
    a = np.arange(n) * (2 * math.pi / n)
    return np.asarray(centre, np.float64)[None] + radius * np.stack([np.cos(a), np.sin(a)], 1)


def _sector_band(centre, r_in: float, r_out: float, a0: float, a1: float) -> np.ndarray:
    """Outline of the part of an annulus between angles a0 and a1."""
    outer = _arc_points(centre, r_out, a0, a1)
    inner = _arc_points(centre, max(r_in, 0.0), a1, a0) if r_in > 1e-3 else np.asarray(centre, np.float64)[None]
    return np.concatenate([outer, inner])


def _rect(p0, p1, width: float) -> np.ndarray:
    """A rectangle ``(4, 2)`` of ``width`` along the segment p0 -> p1."""
    p0, p1 = np.asarray(p0, np.float64), np.asarray(p1, np.float64)
    d = p1 - p0
    n = _left(d / np.linalg.norm(d)) * 0.5 * width
    return np.array([p0 - n, p1 - n, p1 + n, p0 + n])


def _zebra(centre, along: np.ndarray, half_span: float, depth: float, stripe: float = 0.5) -> list[np.ndarray]:
    """Zebra crossing stripes (rectangles) across a road: ``along`` is the road direction (unit)."""
    across = _left(along)
    out = []
    for c in np.arange(-half_span + 0.5 * stripe, half_span - 0.5 * stripe + 1e-9, 2 * stripe):
        p = np.asarray(centre) + across * c
        out.append(_rect(p - along * 0.5 * depth, p + along * 0.5 * depth, stripe))
    return out


def _chunks(s: np.ndarray, length_m: float) -> list[tuple[int, int]]:
    """Index ranges ``[i0, i1]`` (inclusive, sharing their end points) of about ``length_m`` each."""
    if len(s) < 2:
        return []
    n = max(1, int(math.ceil((s[-1] - s[0]) / length_m - 1e-9)))
    cuts = np.searchsorted(s, s[0] + np.arange(1, n) * (s[-1] - s[0]) / n)
    bounds = [0] + [int(c) for c in cuts] + [len(s) - 1]
    return [(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Inclusive index ranges of the True runs of ``mask`` (at least two samples long)."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    starts, ends = np.nonzero(d == 1)[0], np.nonzero(d == -1)[0] - 1
    return [(int(a), int(b)) for a, b in zip(starts, ends) if b > a]


# ----------------------------------------------------------------------------- strip drawing
def _band(strip: RoadStrip, off_a, off_b, chunk_m: float = CHUNK_M) -> list[np.ndarray]:
    """Polygons of the band between lateral offsets ``off_a`` and ``off_b`` (m), chunked."""
    a, b = strip.offset_xy(off_a), strip.offset_xy(off_b)
    return [np.concatenate([a[i0:i1 + 1], b[i0:i1 + 1][::-1]]) for i0, i1 in _chunks(strip.s, chunk_m)]


def _outside_junctions(points: np.ndarray, junctions: list[Junction]) -> np.ndarray:
    ok = np.ones(len(points), bool)
    for j in junctions:
        ok &= np.linalg.norm(points - j.centre_xy, axis=1) > j.radius_m
    return ok


def _line_runs(points: np.ndarray, mask: np.ndarray, width: float, mat: Material, dash,
               junctions: list[Junction] = ()) -> list:
    """Painted lines along ``points`` where ``mask`` holds and outside junction areas, chunked."""
    out = []
    mask = mask & _outside_junctions(points, list(junctions))
    for i0, i1 in _runs(mask):
        pts = points[i0:i1 + 1]
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        for a, b in _chunks_exact(s, LINE_CHUNK_M):
            out.append((pts[a:b + 1].copy(), width, mat, dash))
    return out


def _chunks_exact(s: np.ndarray, length_m: float) -> list[tuple[int, int]]:
    """Index ranges cut at multiples of ``length_m`` (so a dash pattern runs on across chunks)."""
    cuts = np.searchsorted(s, np.arange(1, int(s[-1] // length_m) + 1) * length_m)
    bounds = sorted(set([0] + [int(c) for c in cuts if 0 < c < len(s) - 1] + [len(s) - 1]))
    return [(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def _strip_layers(strip: RoadStrip, style: RoadStyle, junctions: list[Junction]) -> _Layers:
    """Shoulders, sidewalks, curbs, asphalt and lines of one strip."""
    L = _Layers()
    lh, rh = strip.left_half, strip.right_half
    c = CURB_M if style.curb else 0.0
    for side in (1.0, -1.0):
        edge = lh if side > 0 else rh
        if style.shoulder_m > 0:
            L.dirt += _band(strip, side * edge, side * (edge + style.shoulder_m))
        if style.sidewalk_m > 0:
            inner = edge + c + style.verge_m
            L.sidewalk += _band(strip, side * inner, side * (inner + style.sidewalk_m))
        if style.curb:
            L.curb += _band(strip, side * edge, side * (edge + c))
    L.asphalt += _band(strip, -rh, lh)
    # painted lines, off inside junction areas
    ok = _outside_junctions(strip.axis_xy, junctions)
    half = style.half_width_m
    carriage = 0.5 * style.carriageway_m
    full = (np.abs(lh - half) < 0.05) & (np.abs(rh - half) < 0.05)
    if style.edge_lines:
        for side, edge in ((1.0, lh), (-1.0, rh)):
            L.lines += _line_runs(strip.offset_xy(side * (edge - EDGE_LINE_INSET_M)), ok, LINE_W_M,
                                  Material.MARKING_WHITE, None, junctions)
            if style.bike_lane_m > 0:
                has_bike = edge > carriage + 1.0
                L.lines += _line_runs(strip.offset_xy(side * carriage), ok & has_bike, LINE_W_M,
                                      Material.MARKING_WHITE, None, junctions)
    if style.lanes == 2 and style.centre_line != "none":
        mat = Material.MARKING_WHITE if style.centre_line == "white" else Material.MARKING_YELLOW
        L.lines += _line_runs(strip.axis_xy, ok & full, LINE_W_M, mat, CENTRE_DASH)
    return L


# ----------------------------------------------------------------------------- strip building
class _StripBuilder:
    """Accumulates axis points of one strip."""

    def __init__(self):
        self.xy, self.kappa, self.lh, self.rh, self.lead_s = [], [], [], [], []

    def add(self, xy, kappa, lh, rh, lead_s) -> None:
        xy = np.asarray(xy, np.float64).reshape(-1, 2)
        n = len(xy)
        for lst, v in ((self.kappa, kappa), (self.lh, lh), (self.rh, rh), (self.lead_s, lead_s)):
            lst.append(np.broadcast_to(np.asarray(v, np.float64), (n,)).copy())
        self.xy.append(xy)

    def add_straight(self, p0, p1, half: float, include_start: bool) -> None:
        """Straight axis from p0 to p1 (full width), sampled every SAMPLE_STEP_M."""
        p0, p1 = np.asarray(p0, np.float64), np.asarray(p1, np.float64)
        n = max(1, int(math.ceil(np.linalg.norm(p1 - p0) / SAMPLE_STEP_M)))
        t = np.arange(0 if include_start else 1, n + 1) / n
        self.add(p0[None] + t[:, None] * (p1 - p0)[None], 0.0, half, half, np.nan)

    @property
    def last_xy(self) -> np.ndarray:
        return self.xy[-1][-1]

    def finish(self) -> RoadStrip | None:
        if not self.xy:
            return None
        xy = np.concatenate(self.xy)
        cols = [np.concatenate(v) for v in (self.kappa, self.lh, self.rh, self.lead_s)]
        keep = np.ones(len(xy), bool)
        keep[1:] = np.linalg.norm(np.diff(xy, axis=0), axis=1) > 1e-6
        xy = xy[keep]
        cols = [c[keep] for c in cols]
        if len(xy) < 2:
            return None
        d = np.gradient(xy, axis=0)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
        return RoadStrip(xy, np.stack([-d[:, 1], d[:, 0]], 1), s, cols[1], cols[2], cols[0], cols[3])


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def _narrow_halves(piece: Piece, u: np.ndarray, style: RoadStyle):
    """Left/right half-widths about the axis along a narrow piece (``u``: m from its start)."""
    p, half, o = piece.params, style.half_width_m, style.lead_offset_m
    left_n = p["offset_m"] + 0.5 * p["width_m"] - o
    right_n = 0.5 * p["width_m"] - p["offset_m"] + o
    f = _smoothstep(u / p["taper_m"]) * _smoothstep((p["length_m"] - u) / p["taper_m"])
    return half + (left_n - half) * f, half + (right_n - half) * f


# ----------------------------------------------------------------------------- junction geometry
def _fillet_layers(F, rf: float, a0: float, a1: float, fill_points, style: RoadStyle) -> _Layers:
    """A kerb corner: asphalt outside the circle (F, rf) between angles a0..a1, with curb and sidewalk
    inside it. ``fill_points`` close the asphalt polygon on the road side of the arc."""
    L = _Layers()
    arc = _arc_points(F, rf, a0, a1)
    L.asphalt.append(np.concatenate([arc, np.asarray(fill_points, np.float64).reshape(-1, 2)]))
    c = CURB_M if style.curb else 0.0
    if style.curb:
        L.curb.append(_sector_band(F, rf - c, rf, a0, a1))
    if style.shoulder_m > 0:
        L.dirt.append(_sector_band(F, rf - style.shoulder_m, rf, a0, a1))
    if style.sidewalk_m > 0:
        r_out = rf - c - style.verge_m
        if r_out > 0.05:
            L.sidewalk.append(_sector_band(F, r_out - style.sidewalk_m, r_out, a0, a1))
    return L


def _intersection(piece: Piece, pose, style: RoadStyle):
    """Junction of a right-angle turn, and the strip extensions it needs.

    ``pose`` is the lead's pose at the start of the turn. Returns (junction, end point of the
    incoming strip's straight extension, start point of the outgoing strip's backward extension).
    """
    p = piece.params
    sigma = 1.0 if p["direction"] == "left" else -1.0
    r, rc = p["radius_m"], p["corner_radius_m"]
    o, H = style.lead_offset_m, style.half_width_m
    P = np.array(pose[:2])
    e1 = _unit(pose[2])
    e2 = _left(e1)
    IC = P + (r - sigma * o) * e1 + o * e2
    out_dir = sigma * e2
    reach = H + rc + ARM_M
    through_end = IC + reach * e1 if p["layout"] == "cross" else IC.copy()
    back_start = IC - reach * out_dir
    keep_out = H + rc + 5.0
    J = Junction("intersection", IC, keep_out, piece.index)
    # kerb corners, quadrant (a along e1, b along e2); a tee has no far corners
    for a in ((-1.0, 1.0) if p["layout"] == "cross" else (-1.0,)):
        for b in (-1.0, 1.0):
            K = IC + a * H * e1 + b * H * e2
            F = IC + a * (H + rc) * e1 + b * (H + rc) * e2
            d0, d1 = -a * e1, -b * e2
            J.layers.add(_fillet_layers(F, rc, math.atan2(d0[1], d0[0]), _unwrap_to(math.atan2(d1[1], d1[0]),
                                        math.atan2(d0[1], d0[0])), [K], style))
    if style.has_markings and style.lanes == 2:
        arms = [-e1, e2, -e2] + ([e1] if p["layout"] == "cross" else [])
        carriage = 0.5 * style.carriageway_m
        for u in arms:
            d = -u  # heading of traffic approaching the junction on this arm
            nr = -_left(d)  # right of that heading
            stop = IC + u * (H + rc + 4.6)
            J.layers.top.append((_rect(stop + nr * 0.15, stop + nr * (carriage - 0.15), 0.4), Material.MARKING_WHITE))
            zebra_c = IC + u * (H + rc + 2.3)
            for z in _zebra(zebra_c, u, carriage, 3.0):
                J.layers.top.append((z, Material.MARKING_WHITE))
    return J, through_end, back_start


def _unwrap_to(a: float, ref: float) -> float:
    """``a`` shifted by a multiple of 2 pi to lie within pi of ``ref``."""
    return ref + float(wrap_angle(a - ref))


def _roundabout(piece: Piece, pose0, style: RoadStyle, lead_xy_near: np.ndarray):
    """Junction of a roundabout and its arms.

    ``pose0`` is the lead's pose at the start of the piece; ``lead_xy_near`` the lead's samples in
    and around the roundabout (to keep the kerb corners clear of its path). Returns (junction,
    end point of the incoming strip's extension or None, start of the outgoing strip's extension,
    extra arm strips).
    """
    p = piece.params
    shape = _roundabout_shape(p, style, f"piece {piece.index}")
    o, H = style.lead_offset_m, style.half_width_m
    P0 = np.array(pose0[:2])
    h_in = pose0[2]
    e1 = _unit(h_in)
    C = P0 + (p["approach_m"] + shape.fillet_x) * e1 + o * _left(e1)
    Ro, Ri = shape.outer_r, shape.island_r
    J = Junction("roundabout", C, Ro + 3.0, piece.index, island_radius_m=Ri)
    phi_in = h_in + math.pi
    phi_out = h_in + math.radians(p["exit_deg"])
    arm_angles = [phi_in]
    if abs(wrap_angle(phi_out - phi_in)) > math.radians(20):
        arm_angles.append(phi_out)
    if p["extra_arms"]:
        for k in (1, 2, 3):
            a = phi_in + k * 0.5 * math.pi
            if all(abs(wrap_angle(a - b)) > math.radians(40) for b in arm_angles):
                arm_angles.append(a)
    c = CURB_M if style.curb else 0.0
    # circulating ring with its outer curb, verge and sidewalk
    if style.sidewalk_m > 0:
        J.layers.sidewalk.append(_disc(C, Ro + c + style.verge_m + style.sidewalk_m))
        if style.verge_m > 0:
            J.layers.grass.append(_disc(C, Ro + c + style.verge_m))
    if style.shoulder_m > 0:
        J.layers.dirt.append(_disc(C, Ro + style.shoulder_m))
    if style.curb:
        J.layers.curb.append(_disc(C, Ro + c))
    J.layers.asphalt.append(_disc(C, Ro))
    J.layers.top.append((_disc(C, Ri), Material.CURB))
    J.layers.top.append((_disc(C, max(Ri - 0.3, 0.5)), Material.ISLAND))
    arms = []
    for a in arm_angles:
        u = _unit(a)
        for side in (1.0, -1.0):
            J.layers.add(_roundabout_corner(C, u, side, Ro, H, p["corner_radius_m"], style, lead_xy_near))
        if style.has_markings:
            d = -u
            nr = -_left(d)
            g = C + u * (Ro + 0.45)
            lo, hi = (0.15, 0.5 * style.carriageway_m - 0.15) if style.lanes == 2 else \
                (-0.5 * style.carriageway_m + 0.15, 0.5 * style.carriageway_m - 0.15)
            for t in np.arange(lo, hi - 0.3 + 1e-9, 0.8):
                J.layers.top.append((_rect(g + nr * t, g + nr * min(t + 0.5, hi), 0.3), Material.MARKING_WHITE))
        if a not in (phi_in, phi_out):
            b = _StripBuilder()
            b.add_straight(C + u * (Ro - 1.0), C + u * (Ro + ARM_M), H, include_start=True)
            arms.append(b.finish())
    in_end = C - (Ro - 1.0) * e1 if shape.fillet_x > Ro - 1.0 else None
    out_start = C + (Ro - 1.0) * _unit(phi_out)
    return J, in_end, out_start, arms


def _roundabout_corner(C, u, side, Ro, H, rf_max, style, lead_xy_near) -> _Layers:
    """Kerb fillet where one side of an arm (outward direction ``u``) meets the ring.

    The fillet circle is tangent to the arm's edge line and to the ring's outer circle; its radius
    shrinks from ``rf_max`` until the lead's path keeps 1.45 m from it (0.95 m half width + 0.5 m).
    """
    n = _left(u) * side
    rf = rf_max
    while True:
        along = math.sqrt((Ro + rf) ** 2 - (H + rf) ** 2) if Ro + rf > H + rf else 0.0
        F = C + u * along + n * (H + rf)
        clear = np.min(np.linalg.norm(lead_xy_near - F, axis=1)) - rf if len(lead_xy_near) else np.inf
        if clear >= LEAD_HALF_WIDTH_M + 0.5 or rf <= 1.0:
            break
        rf = max(1.0, rf * 0.8)
    T1_dir = -n
    T2_dir = (C - F) / np.linalg.norm(C - F)
    a0 = math.atan2(T1_dir[1], T1_dir[0])
    a1 = _unwrap_to(math.atan2(T2_dir[1], T2_dir[0]), a0)
    T2 = F + rf * T2_dir
    q1 = C + (T2 - C) * (Ro - 1.0) / Ro
    e_along = math.sqrt(max((Ro - 1.0) ** 2 - H * H, 0.0))
    E = C + u * e_along + n * H
    return _fillet_layers(F, rf, a0, a1, [q1, E], style)


# ----------------------------------------------------------------------------- building
def build_road(pieces, style: RoadStyle | dict | None = None, start_pose=(0.0, 0.0, 0.0),
               where: str = "route") -> Road:
    """Chain the pieces from ``start_pose`` (x_m, y_m, yaw_rad) and build the road around them.

    Raises:
        FisheyeFollowError: for a bad piece or road style (the message names the field).
    """
    if not isinstance(style, RoadStyle):
        style = RoadStyle.from_dict(style)
    parsed = parse_route(pieces, style, where)
    segs, seg_piece = [], []
    for pc in parsed:
        segs += list(pc.segs)
        seg_piece += [pc.index] * len(pc.segs)
    x0, y0, h0 = (float(v) for v in start_pose)
    smp = _integrate(segs, x0, y0, h0, SAMPLE_STEP_M)
    path = Polyline.from_points(smp.xy)
    if len(path.xy) != len(smp.xy):
        raise FisheyeFollowError(f"{where}: the route has zero-length pieces")
    seg_piece = np.asarray(seg_piece)
    lead_piece = seg_piece[smp.seg]
    junction = np.array([segs[i].junction for i in smp.seg])
    piece_ranges = []
    for pc in parsed:
        idx = np.nonzero(lead_piece == pc.index)[0]
        start = float(path.s[idx[0] - 1]) if idx[0] > 0 else 0.0
        piece_ranges.append((start, float(path.s[idx[-1]])))
    strips, junctions, left_m, right_m = _build_strips(parsed, style, smp, path, lead_piece, junction)
    return Road(style, parsed, path, smp.heading, smp.kappa, lead_piece, junction, left_m, right_m, piece_ranges,
                strips, junctions)


def _build_strips(parsed, style, smp: _Samples, path: Polyline, lead_piece, junction):
    """Road strips along the lead's lanes, broken at junctions; the junctions themselves."""
    o, H = style.lead_offset_m, style.half_width_m
    n_lead = np.stack([-np.sin(smp.heading), np.cos(smp.heading)], 1)
    axis = smp.xy + o * n_lead
    axis_kappa = smp.kappa / (1.0 - o * smp.kappa)
    left_m = np.full(len(smp.xy), np.nan)
    right_m = np.full(len(smp.xy), np.nan)
    strips, junctions = [], []
    cur = _StripBuilder()
    back = _unit(smp.heading[0] + math.pi)
    cur.add_straight(axis[0] + LEAD_IN_M * back, axis[0], H, include_start=True)
    for pc in parsed:
        idx = np.nonzero(lead_piece == pc.index)[0]
        on = idx[~junction[idx]]
        if pc.kind in ON_ROAD_KINDS:
            lh, rh = np.full(len(on), H), np.full(len(on), H)
            if pc.kind == "narrow":
                start = path.s[idx[0] - 1] if idx[0] > 0 else 0.0
                lh, rh = _narrow_halves(pc, path.s[on] - start, style)
            cur.add(axis[on], axis_kappa[on], lh, rh, path.s[on])
            left_m[on], right_m[on] = lh + o, rh - o
            continue
        first_j = idx[junction[idx]][0]
        last_j = idx[junction[idx]][-1]
        pre, post = on[on < first_j], on[on > last_j]
        if len(pre):
            cur.add(axis[pre], axis_kappa[pre], H, H, path.s[pre])
            left_m[pre], right_m[pre] = H + o, H - o
        j_start = first_j - 1  # the sample where the junction segments begin
        if pc.kind == "intersection":
            pose = (*smp.xy[j_start], smp.heading[j_start])
            J, through_end, back_start = _intersection(pc, pose, style)
            cur.add_straight(cur.last_xy, through_end, H, include_start=False)
            strips.append(cur.finish())
            cur = _StripBuilder()
            cur.add_straight(back_start, axis[last_j], H, include_start=True)
        else:
            i0 = np.nonzero(lead_piece == pc.index)[0][0] - 1
            pose0 = (*smp.xy[max(i0, 0)], smp.heading[max(i0, 0)])
            J, in_end, out_start, arms = _roundabout(pc, pose0, style, smp.xy[idx])
            if in_end is not None:
                cur.add_straight(cur.last_xy, in_end, H, include_start=False)
            strips.append(cur.finish())
            strips += arms
            cur = _StripBuilder()
            cur.add_straight(out_start, axis[last_j], H, include_start=True)
        junctions.append(J)
        if len(post):
            cur.add(axis[post], axis_kappa[post], H, H, path.s[post])
            left_m[post], right_m[post] = H + o, H - o
    end_dir = _unit(smp.heading[-1])
    cur.add_straight(cur.last_xy, cur.last_xy + LEAD_IN_M * end_dir, H, include_start=False)
    strips.append(cur.finish())
    return [s for s in strips if s is not None], junctions, left_m, right_m


# ----------------------------------------------------------------------------- queries
class SegmentIndex:
    """Spatial hash of a polyline's segments: exact distances from points and polygons to it.

    Args:
        xy: ``(K, 2)`` polyline vertices (m). Segments longer than half a cell are subdivided.
        cell_m: hash cell size (m).
    """

    def __init__(self, xy, cell_m: float = 4.0):
        pts = np.asarray(xy, np.float64).reshape(-1, 2)
        seg_len = np.linalg.norm(np.diff(pts, axis=0), axis=1) if len(pts) > 1 else np.zeros(0)
        if len(seg_len) and seg_len.max() > 0.5 * cell_m:
            pts = Polyline.from_points(pts).resampled(0.25 * cell_m).xy
        if len(pts) == 1:
            pts = np.concatenate([pts, pts])
        self.a, self.b = pts[:-1], pts[1:]
        self.cell = float(cell_m)
        cells = {}
        ia = np.floor(self.a / self.cell).astype(np.int64)
        ib = np.floor(self.b / self.cell).astype(np.int64)
        for k in range(len(self.a)):
            for cx in {ia[k, 0], ib[k, 0]}:
                for cy in {ia[k, 1], ib[k, 1]}:
                    cells.setdefault((int(cx), int(cy)), []).append(k)
        self.cells = {key: np.asarray(v, np.int64) for key, v in cells.items()}

    def _candidates(self, lo, hi) -> np.ndarray:
        c0 = np.floor(np.asarray(lo) / self.cell).astype(int)
        c1 = np.floor(np.asarray(hi) / self.cell).astype(int)
        found = [self.cells[(cx, cy)] for cx in range(c0[0], c1[0] + 1) for cy in range(c0[1], c1[1] + 1)
                 if (cx, cy) in self.cells]
        return np.unique(np.concatenate(found)) if found else np.zeros(0, np.int64)

    def point_distance(self, points_xy, max_m: float) -> np.ndarray:
        """``(N,)`` distance (m) from each point to the polyline, ``inf`` where it is beyond ``max_m``."""
        p = np.asarray(points_xy, np.float64).reshape(-1, 2)
        out = np.full(len(p), np.inf)
        if len(p) == 0:
            return out
        cand = self._candidates(p.min(0) - max_m, p.max(0) + max_m)
        if len(cand) == 0:
            return out
        for i0 in range(0, len(p), 256):
            d = _point_seg_dist(p[i0:i0 + 256], self.a[cand], self.b[cand]).min(axis=1)
            out[i0:i0 + 256] = np.where(d <= max_m, d, np.inf)
        return out

    def polygon_distance(self, poly_xy, max_m: float) -> float:
        """Distance (m) from a polygon (boundary and inside) to the polyline; ``inf`` beyond ``max_m``."""
        poly = np.asarray(poly_xy, np.float64).reshape(-1, 2)
        cand = self._candidates(poly.min(0) - max_m, poly.max(0) + max_m)
        if len(cand) == 0:
            return math.inf
        a, b = self.a[cand], self.b[cand]
        pa, pb = poly, np.roll(poly, -1, axis=0)
        d = min(_point_seg_dist(pa, a, b).min(), _point_seg_dist(a, pa, pb).min(), _point_seg_dist(b, pa, pb).min())
        if _segments_cross(pa, pb, a, b) or MplPath(poly).contains_points(a).any():
            d = 0.0
        return float(d) if d <= max_m else math.inf


    def convex_distances(self, polys, max_m: float, batch: int = 16) -> np.ndarray:
        """``(P,)`` distances (m) from convex polygons ``(P, V, 2)`` to the polyline (``inf`` beyond
        ``max_m``); 0 where the polyline crosses or enters a polygon."""
        polys = np.asarray(polys, np.float64)
        out = np.full(len(polys), np.inf)
        for i0 in range(0, len(polys), batch):
            chunk = polys[i0:i0 + batch]
            cand = self._candidates(chunk.reshape(-1, 2).min(0) - max_m, chunk.reshape(-1, 2).max(0) + max_m)
            if len(cand) == 0:
                continue
            out[i0:i0 + batch] = _convex_polyline_dist(chunk, self.a[cand], self.b[cand])
        return np.where(out <= max_m, out, np.inf)


def _convex_polyline_dist(polys: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(P,)`` exact distances between convex polygons ``(P, V, 2)`` and segments ``a -> b`` ``(S, 2)``."""
    P, V, _ = polys.shape
    verts = polys.reshape(-1, 2)
    d_vert = _point_seg_dist(verts, a, b).min(axis=1).reshape(P, V).min(axis=1)
    e0, e1 = verts, np.roll(polys, -1, axis=1).reshape(-1, 2)
    ends = np.concatenate([a, b[-1:]])
    d_end = _point_seg_dist(ends, e0, e1).reshape(len(ends), P, V).min(axis=(0, 2))
    d = np.minimum(d_vert, d_end)
    # a segment end inside a polygon (convex: on the inner side of every edge) -> 0
    edge = (e1 - e0).reshape(P, V, 2)
    rel = ends[:, None, None, :] - polys[None]
    cross = edge[None, ..., 0] * rel[..., 1] - edge[None, ..., 1] * rel[..., 0]
    inside = (np.all(cross >= 0, axis=2) | np.all(cross <= 0, axis=2)).any(axis=0)
    # proper crossings of polygon edges and segments
    def orient(p, q, r):
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])
    A0, A1 = e0[:, None], e1[:, None]
    d1, d2 = orient(A0, A1, a[None]), orient(A0, A1, b[None])
    d3, d4 = orient(a[None], b[None], A0), orient(a[None], b[None], A1)
    crosses = ((d1 * d2 < 0) & (d3 * d4 < 0)).reshape(P, V, -1).any(axis=(1, 2))
    return np.where(inside | crosses, 0.0, d)


def _point_seg_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(N, S)`` distances from points ``(N, 2)`` to segments ``a -> b`` ``(S, 2)``."""
    ab = b - a
    L2 = np.maximum((ab * ab).sum(1), 1e-18)
    t = np.clip(((p[:, None, :] - a[None]) * ab[None]).sum(-1) / L2[None], 0.0, 1.0)
    dx = p[:, None, 0] - (a[None, :, 0] + t * ab[None, :, 0])
    dy = p[:, None, 1] - (a[None, :, 1] + t * ab[None, :, 1])
    return np.sqrt(dx * dx + dy * dy)


def _segments_cross(a0, a1, b0, b1) -> bool:
    """Whether any segment a0->a1 ``(N, 2)`` properly crosses any b0->b1 ``(S, 2)``."""
    def orient(p, q, r):
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])
    A0, A1 = a0[:, None], a1[:, None]
    B0, B1 = b0[None], b1[None]
    d1, d2 = orient(A0, A1, B0), orient(A0, A1, B1)
    d3, d4 = orient(B0, B1, A0), orient(B0, B1, A1)
    return bool(np.any((d1 * d2 < 0) & (d3 * d4 < 0)))


class MaterialRaster:
    """The ground's materials painted on a grid, as the renderer paints them (lines left out).

    Cell ``[row, col]`` covers ``x = x0 + (col + 0.5) * res``, ``y = y0 + (row + 0.5) * res``.
    Memory is ``(width / res) * (height / res)`` bytes (about 5 MB for 600 x 500 m at 0.25 m).
    """

    def __init__(self, ground: GroundLayer, bounds, res_m: float = 0.25):
        xmin, ymin, xmax, ymax = bounds
        self.res = float(res_m)
        self.x0, self.y0 = float(xmin), float(ymin)
        w = int(math.ceil((xmax - xmin) / self.res)) + 1
        h = int(math.ceil((ymax - ymin) / self.res)) + 1
        self.material = np.full((h, w), int(Material.GRASS), np.uint8)
        for poly, mat in ground.polygons:
            if len(poly) >= 3:
                cv2.fillPoly(self.material, [self._px(poly)], int(mat), lineType=cv2.LINE_8, shift=4)
        self._masks = {}

    def _px(self, pts) -> np.ndarray:
        scale = 16.0 / self.res
        return np.round((np.asarray(pts, np.float64) - [self.x0, self.y0]) * scale - 8.0).astype(np.int32)

    def mask(self, materials, margin_m: float = 0.0) -> np.ndarray:
        """Boolean grid of the cells of any of ``materials``, grown by ``margin_m``."""
        key = (tuple(sorted(int(m) for m in materials)), round(margin_m, 3))
        if key not in self._masks:
            lut = np.zeros(256, np.uint8)
            lut[list(key[0])] = 1
            m = lut[self.material]
            r = int(math.ceil(margin_m / self.res))
            if r > 0:
                m = cv2.dilate(m, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)))
            self._masks[key] = m.astype(bool)
        return self._masks[key]

    def polygon_hits(self, poly_xy, mask: np.ndarray) -> bool:
        """Whether the polygon covers any True cell of ``mask`` (cells outside the grid are False)."""
        px = self._px(poly_xy)
        lo = np.floor(px.min(0) / 16.0).astype(int) - 1
        hi = np.ceil(px.max(0) / 16.0).astype(int) + 1
        h, w = mask.shape
        c0, r0 = max(lo[0], 0), max(lo[1], 0)
        c1, r1 = min(hi[0], w - 1), min(hi[1], h - 1)
        if c1 < c0 or r1 < r0:
            return False
        win = np.zeros((r1 - r0 + 1, c1 - c0 + 1), np.uint8)
        cv2.fillPoly(win, [px - np.array([c0 * 16, r0 * 16], np.int32)], 1, lineType=cv2.LINE_8, shift=4)
        if (win.astype(bool) & mask[r0:r1 + 1, c0:c1 + 1]).any():
            return True
        # polygons smaller than a cell may fill none: test the cells under their vertices too
        col, row = np.floor((px + 8) / 16.0).astype(int).T
        inside = (col >= 0) & (row >= 0) & (col < w) & (row < h)
        return bool(mask[row[inside], col[inside]].any())

    def fill(self, poly_xy, mask: np.ndarray) -> None:
        """Set the cells under a polygon to True in ``mask`` (for occupancy grids)."""
        m = mask.view(np.uint8)
        cv2.fillPoly(m, [self._px(poly_xy)], 1, lineType=cv2.LINE_8, shift=4)

    def at(self, points_xy) -> np.ndarray:
        """``(N,)`` Material of the cells under points (GRASS outside the grid)."""
        p = np.asarray(points_xy, np.float64).reshape(-1, 2)
        col = np.floor((p[:, 0] - self.x0) / self.res).astype(int)
        row = np.floor((p[:, 1] - self.y0) / self.res).astype(int)
        inside = (col >= 0) & (row >= 0) & (col < self.material.shape[1]) & (row < self.material.shape[0])
        out = np.full(len(p), int(Material.GRASS), np.uint8)
        out[inside] = self.material[row[inside], col[inside]]
        return out


def ground_bounds(ground: GroundLayer, margin_m: float = 0.0) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax) of all ground polygons and lines (m)."""
    pts = [p for p, _ in ground.polygons] + [q for q, *_ in ground.lines]
    allp = np.concatenate([np.asarray(p).reshape(-1, 2) for p in pts]) if pts else np.zeros((1, 2))
    lo, hi = allp.min(0) - margin_m, allp.max(0) + margin_m
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])
