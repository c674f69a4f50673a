"""Articulated shapes of road users as renderer primitives: cars, cyclists, pedestrians.

Every function takes the object's pose on the ground ``(x, y, yaw)`` in the world frame and returns
:class:`~fisheye_follow.sim.scene_types.Primitives`. For cars the pose is the rear-axle centre (the
ISO 8855 reference point of the project); for cyclists and pedestrians it is the point between the
wheels / feet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..protocol import CarSize
from .scene_types import InstanceClass, Primitives

GLASS_RGB = (0.10, 0.13, 0.16)
TYRE_RGB = (0.05, 0.05, 0.05)
UNDERBODY_RGB = (0.03, 0.03, 0.03)
BUMPER_RGB = (0.12, 0.12, 0.12)
PLATE_RGB = (0.85, 0.85, 0.80)
TAIL_RGB = (0.85, 0.06, 0.05)
HEAD_RGB = (0.95, 0.93, 0.80)

#: Body colours of real car fleets (white, black, greys and silver dominate).
CAR_PALETTE = np.array([
    (0.85, 0.85, 0.85), (0.92, 0.92, 0.90), (0.06, 0.06, 0.07), (0.35, 0.36, 0.38), (0.60, 0.61, 0.63),
    (0.55, 0.08, 0.07), (0.10, 0.18, 0.42), (0.20, 0.30, 0.22), (0.70, 0.55, 0.30), (0.30, 0.45, 0.65),
    (0.80, 0.45, 0.10),
])


@dataclass(frozen=True)
class CarStyle:
    """Dimensions (m) and body colour (linear RGB in [0, 1]) of one car."""

    length_m: float
    width_m: float
    height_m: float
    wheelbase_m: float
    rear_overhang_m: float
    body_rgb: tuple[float, float, float]

    @staticmethod
    def from_size(size: CarSize, body_rgb=(0.85, 0.85, 0.85)) -> "CarStyle":
        return CarStyle(size.length_m, size.width_m, size.height_m, size.wheelbase_m, size.rear_overhang_m,
                        tuple(float(c) for c in body_rgb))


def random_car_style(rng: np.random.Generator) -> CarStyle:
    """A plausible passenger car: small hatchback to large SUV, a fleet colour."""
    length = rng.uniform(3.8, 5.0)
    width = rng.uniform(1.68, 1.95)
    height = rng.uniform(1.40, 1.80)
    wheelbase = length * rng.uniform(0.58, 0.62)
    rear = (length - wheelbase) * rng.uniform(0.42, 0.50)
    colour = CAR_PALETTE[rng.integers(len(CAR_PALETTE))] * rng.uniform(0.9, 1.05)
    return CarStyle(length, width, height, wheelbase, rear, tuple(np.clip(colour, 0, 1).tolist()))


def _place(local_xyz: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
    """Local ``(N, 3)`` offsets of a body frame at ``(x, y, yaw)`` -> world ``(N, 3)``."""
    c, s = math.cos(yaw), math.sin(yaw)
    out = np.empty_like(local_xyz, dtype=np.float32)
    out[:, 0] = x + c * local_xyz[:, 0] - s * local_xyz[:, 1]
    out[:, 1] = y + s * local_xyz[:, 0] + c * local_xyz[:, 1]
    out[:, 2] = local_xyz[:, 2]
    return out


def _boxes(parts, x, y, yaw, instance_id, cls) -> Primitives:
    """parts: rows of (cx, cy, cz, hx, hy, hz, r, g, b, emission, yaw_offset) in the body frame."""
    a = np.asarray(parts, dtype=np.float32).reshape(-1, 11)
    n = len(a)
    return Primitives(
        box_centre=_place(a[:, 0:3], x, y, yaw), box_half=a[:, 3:6].copy(),
        box_yaw=(yaw + a[:, 10]).astype(np.float32), box_colour=a[:, 6:9].copy(), box_emission=a[:, 9].copy(),
        box_id=np.full(n, instance_id, np.int32), box_class=np.full(n, int(cls), np.int8))


def car_primitives(x: float, y: float, yaw: float, style: CarStyle, instance_id: int, cls: InstanceClass,
                   lights_on: bool = False, brake_on: bool = False) -> Primitives:
    """A car (about 14 boxes): body, bonnet, cabin glass, roof, bumpers, wheels, lights, plate.

    ``(x, y)`` is the rear-axle centre on the ground, ``yaw`` the heading. Tail lights glow when
    ``lights_on`` (dimly) or ``brake_on`` (brightly); headlights glow when ``lights_on``.
    """
    L, W, H = style.length_m, style.width_m, style.height_m
    rear, front = -style.rear_overhang_m, style.length_m - style.rear_overhang_m
    body = style.body_rgb
    clear = 0.17  # ground clearance
    belt = clear + 0.55 * (H - clear)  # top of the lower body
    wheel_r = 0.31 if H < 1.6 else 0.35
    cabin_rear = rear + 0.35 * (L / 4.5)
    cabin_front = front - 1.25 * (L / 4.5)
    roof_h = 0.06
    tail_e = 1.0 if brake_on else (0.45 if lights_on else 0.0)
    head_e = 1.0 if lights_on else 0.0
    cx_body = 0.5 * (rear + front)
    parts = [
        # lower body, bumpers and underbody
        (cx_body, 0, 0.5 * (clear + 0.12 + belt), 0.5 * L - 0.08, 0.5 * W, 0.5 * (belt - clear - 0.12), *body, 0, 0),
        (rear + 0.06, 0, clear + 0.12, 0.07, 0.5 * W - 0.02, 0.11, *BUMPER_RGB, 0, 0),
        (front - 0.06, 0, clear + 0.12, 0.07, 0.5 * W - 0.02, 0.11, *BUMPER_RGB, 0, 0),
        (cx_body, 0, 0.5 * (0.06 + clear + 0.02), 0.5 * L - 0.3, 0.5 * W - 0.1, 0.5 * (clear + 0.02 - 0.06),
         *UNDERBODY_RGB, 0, 0),
        # cabin: glass with a roof on top and pillars (the glass box sits slightly inside the roof)
        (0.5 * (cabin_rear + cabin_front), 0, 0.5 * (belt + H - roof_h), 0.5 * (cabin_front - cabin_rear),
         0.5 * W - 0.10, 0.5 * (H - roof_h - belt), *GLASS_RGB, 0, 0),
        (0.5 * (cabin_rear + cabin_front), 0, H - 0.5 * roof_h, 0.5 * (cabin_front - cabin_rear) + 0.02,
         0.5 * W - 0.08, 0.5 * roof_h, *body, 0, 0),
        (cabin_rear + 0.04, 0.5 * W - 0.12, 0.5 * (belt + H), 0.05, 0.035, 0.5 * (H - belt), *body, 0, 0),
        (cabin_rear + 0.04, -(0.5 * W - 0.12), 0.5 * (belt + H), 0.05, 0.035, 0.5 * (H - belt), *body, 0, 0),
        # tail lights, plate, headlights
        (rear - 0.005, 0.5 * W - 0.18, belt - 0.08, 0.02, 0.14, 0.06, *TAIL_RGB, tail_e, 0),
        (rear - 0.005, -(0.5 * W - 0.18), belt - 0.08, 0.02, 0.14, 0.06, *TAIL_RGB, tail_e, 0),
        (rear - 0.01, 0, clear + 0.30, 0.015, 0.26, 0.06, *PLATE_RGB, 0, 0),
        (front + 0.005, 0.5 * W - 0.20, belt - 0.10, 0.02, 0.15, 0.05, *HEAD_RGB, head_e, 0),
        (front + 0.005, -(0.5 * W - 0.20), belt - 0.10, 0.02, 0.15, 0.05, *HEAD_RGB, head_e, 0),
    ]
    for wx in (0.0, style.wheelbase_m):
        for side in (1.0, -1.0):
            parts.append((wx, side * (0.5 * W - 0.14), wheel_r, wheel_r, 0.11, wheel_r, *TYRE_RGB, 0, 0))
    return _boxes(parts, x, y, yaw, instance_id, cls)


def _limb(px, py, z0, z1, half_w, colour):
    """A vertical limb box from height z0 to z1 at body-frame (px, py)."""
    return (px, py, 0.5 * (z0 + z1), half_w, half_w, 0.5 * (z1 - z0), *colour, 0, 0)


def pedestrian_primitives(x: float, y: float, yaw: float, rgb, instance_id: int, phase: float = 0.0,
                          height_m: float = 1.72) -> Primitives:
    """A walking person about ``height_m`` tall; ``phase`` (rad) swings legs and arms."""
    s = height_m / 1.72
    swing = 0.22 * math.sin(phase) * s
    trousers = (0.12, 0.13, 0.18)
    skin = (0.62, 0.45, 0.36)
    parts = [
        _limb(swing, 0.09 * s, 0.0, 0.86 * s, 0.065 * s, trousers),
        _limb(-swing, -0.09 * s, 0.0, 0.86 * s, 0.065 * s, trousers),
        (0, 0, 1.14 * s, 0.12 * s, 0.19 * s, 0.28 * s, *rgb, 0, 0),  # torso
        _limb(-0.7 * swing, 0.25 * s, 0.80 * s, 1.40 * s, 0.045 * s, rgb),
        _limb(0.7 * swing, -0.25 * s, 0.80 * s, 1.40 * s, 0.045 * s, rgb),
    ]
    prims = _boxes(parts, x, y, yaw, instance_id, InstanceClass.PEDESTRIAN)
    head = Primitives.ellipsoid((x, y, 1.58 * s), (0.10 * s, 0.09 * s, 0.12 * s), skin, instance_id,
                                InstanceClass.PEDESTRIAN)
    return Primitives.concat([prims, head])


def cyclist_primitives(x: float, y: float, yaw: float, rgb, instance_id: int, phase: float = 0.0) -> Primitives:
    """A bicycle (wheels, frame) with its rider; ``phase`` (rad) turns the pedals."""
    frame = (0.15, 0.15, 0.17)
    tyre = TYRE_RGB
    r = 0.34
    pedal = 0.17 * math.sin(phase)
    parts = [
        (0.52, 0, r, r, 0.02, r, *tyre, 0, 0),  # front wheel
        (-0.52, 0, r, r, 0.02, r, *tyre, 0, 0),  # rear wheel
        (0.0, 0, 0.62, 0.50, 0.025, 0.03, *frame, 0, 0),  # top tube
        (-0.05, 0, 0.45, 0.03, 0.025, 0.20, *frame, 0, 0),  # seat tube
        (0.48, 0, 0.98, 0.03, 0.25, 0.02, *frame, 0, 0),  # handlebar
        (-0.10, 0, 1.20, 0.13, 0.18, 0.26, *rgb, 0, 0),  # torso, leaning forward
        (0.22, 0.16, 1.08, 0.24, 0.04, 0.04, *rgb, 0, 0),  # arms
        (0.22, -0.16, 1.08, 0.24, 0.04, 0.04, *rgb, 0, 0),
        _limb(0.05 + pedal, 0.11, 0.30 + 0.5 * pedal, 0.88, 0.06, (0.12, 0.13, 0.18)),
        _limb(0.05 - pedal, -0.11, 0.30 - 0.5 * pedal, 0.88, 0.06, (0.12, 0.13, 0.18)),
    ]
    prims = _boxes(parts, x, y, yaw, instance_id, InstanceClass.CYCLIST)
    hx, hy = x + math.cos(yaw) * 0.02, y + math.sin(yaw) * 0.02
    head = Primitives.ellipsoid((hx, hy, 1.62), (0.13, 0.11, 0.12), (0.9, 0.9, 0.9), instance_id,
                                InstanceClass.CYCLIST)
    return Primitives.concat([prims, head])
