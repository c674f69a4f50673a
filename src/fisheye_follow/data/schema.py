"""The behaviour-cloning dataset's schema: what one episode holds, field by field (version 1).

The producer (the generator) fills an :class:`EpisodeRecord`; :mod:`.episode_store` writes it as one
HDF5 file. The tables :data:`IMAGE_FIELDS` and :data:`VECTOR_FIELDS` are the single source of truth
for names, shapes, dtypes, units and frames: the writer, the reader, ``check`` and ``docs/dataset.md``
all follow them.

Frames (coordinate systems):

- ``world``: the simulator's fixed ground frame (x, y in metres, yaw in radians counter-clockwise).
- ``ego``: ISO 8855 vehicle frame of the ego car *at that frame's time*: x forward, y left, z up,
  origin at the rear-axle centre on the ground.
- ``odom``: the ego's drifting odometry frame (dead reckoning from noisy wheel speed and yaw rate;
  its origin is the ego pose at the episode start, and it drifts away from the world frame).
- poses are ``(x_m, y_m, yaw_rad)``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..errors import FisheyeFollowError

#: Version of the on-disk layout. A reader refuses files of any other version.
SCHEMA_VERSION = 1
#: Value of the ``format`` attribute of every episode file.
FORMAT_NAME = "fisheye-follow-episode"

#: Per-pixel classes (the renderer's ``InstanceClass``), index = value of ``cls``.
CLASS_NAMES = ("invalid", "sky", "ground", "static", "lead", "vehicle", "cyclist", "pedestrian")
LEAD_INSTANCE_ID = 1
N_WAYPOINTS = 10
WAYPOINT_SPACING_S = 0.3

#: Depth encoding: uint16 centimetres; 0 = outside the lens circle, 65535 = sky or beyond range.
DEPTH_SCALE_M = 0.01
DEPTH_OUTSIDE = 0
DEPTH_SKY = 65535
DEPTH_MAX_M = (DEPTH_SKY - 1) * DEPTH_SCALE_M  # 655.34 m, the largest finite depth stored
JPEG_QUALITY = 92


class BrokenEpisodeError(FisheyeFollowError):
    """An episode file that must not be used: unreadable, incomplete, of another schema, corrupt.

    ``path`` is the file, ``reasons`` the list of ``"code: detail"`` strings that say what is wrong.
    """

    def __init__(self, path, reasons):
        self.path = str(path)
        self.reasons = [str(r) for r in ([reasons] if isinstance(reasons, str) else reasons)]
        shown = self.reasons[:6] + ([f"... and {len(self.reasons) - 6} more"] if len(self.reasons) > 6 else [])
        super().__init__(f"{self.path}: broken episode: " + "; ".join(shown)
                         + " (run `python -m fisheye_follow.data.check DIR` for a full report)")


@dataclass(frozen=True)
class FieldSpec:
    """One per-frame array. ``shape`` is the shape after the leading N (``"H"``/``"W"`` symbolic)."""

    name: str
    shape: tuple
    dtype: str  # dtype in the EpisodeRecord (and returned by the reader after decoding)
    stored: str  # dtype on disk
    unit: str
    frame: str
    doc: str

    def concrete_shape(self, n: int, h: int, w: int) -> tuple[int, ...]:
        return (n,) + tuple(h if s == "H" else w if s == "W" else int(s) for s in self.shape)


#: Images, each (N, H, W[, 3]); stored per frame, chunk (1, H, W), see :mod:`.episode_store`.
IMAGE_FIELDS: tuple[FieldSpec, ...] = (
    FieldSpec("rgb", ("H", "W", 3), "uint8", "jpeg", "-", "camera",
              "colour image, RGB order, after lens effects; stored as JPEG (quality 92, lossy)"),
    FieldSpec("depth_m", ("H", "W"), "float32", "uint16", "m", "camera ray",
              "distance along the pixel's ray to the first hit; inf = sky; 0 = outside the lens circle; "
              "stored as centimetres (0 outside, 65535 sky or beyond 655.34 m)"),
    FieldSpec("instance_id", ("H", "W"), "int32", "uint16", "-", "camera",
              "object id: 0 ground/sky/invalid, 1 the lead car, >= 2 other objects (< 65535)"),
    FieldSpec("cls", ("H", "W"), "uint8", "uint8", "-", "camera",
              "class: 0 invalid (outside lens), 1 sky, 2 ground, 3 static, 4 lead, 5 vehicle, 6 cyclist, "
              "7 pedestrian"),
)

#: Per-frame vectors, each (N,) or (N, k...).
VECTOR_FIELDS: tuple[FieldSpec, ...] = (
    FieldSpec("t_s", (), "float64", "float64", "s", "-", "simulation time of the frame; t[i] = t[0] + i * dt_s"),
    FieldSpec("ego_pose_world", (3,), "float64", "float64", "m, m, rad", "world", "ego rear-axle pose"),
    FieldSpec("ego_speed_mps", (), "float32", "float32", "m/s", "ego", "ego longitudinal speed"),
    FieldSpec("ego_accel_mps2", (), "float32", "float32", "m/s^2", "ego", "ego longitudinal acceleration"),
    FieldSpec("ego_steer_rad", (), "float32", "float32", "rad", "ego", "front-wheel steering angle, + = left"),
    FieldSpec("odom_pose", (3,), "float64", "float64", "m, m, rad", "odom", "ego pose by (drifting) odometry"),
    FieldSpec("odom_speed_mps", (), "float32", "float32", "m/s", "ego", "odometry (wheel) speed, noisy"),
    FieldSpec("odom_yaw_rate_radps", (), "float32", "float32", "rad/s", "ego", "odometry yaw rate, noisy"),
    FieldSpec("lead_pose_world", (3,), "float64", "float64", "m, m, rad", "world", "lead rear-axle pose"),
    FieldSpec("lead_pose_ego", (3,), "float32", "float32", "m, m, rad", "ego",
              "lead rear-axle pose in the current ego frame"),
    FieldSpec("lead_speed_mps", (), "float32", "float32", "m/s", "lead", "lead longitudinal speed"),
    FieldSpec("lead_accel_mps2", (), "float32", "float32", "m/s^2", "lead", "lead longitudinal acceleration"),
    FieldSpec("waypoints_ego", (N_WAYPOINTS, 2), "float32", "float32", "m", "ego",
              "expert plan: ego rear-axle positions 0.3, 0.6, ... 3.0 s ahead (x, y)"),
    FieldSpec("command_expert", (2,), "float32", "float32", "m/s^2, rad", "ego",
              "expert command (accel_mps2, steer_rad) at this frame"),
    FieldSpec("command_executed", (2,), "float32", "float32", "m/s^2, rad", "ego",
              "command applied to the ego (accel_mps2, steer_rad); differs from command_expert when the generator perturbs the driving or, in a DAgger episode (tag dagger), while the network drives"),
    FieldSpec("gap_m", (), "float32", "float32", "m", "-", "gap from the ego's front bumper to the lead's rear bumper along the lead's driven path"),
    FieldSpec("e_long_m", (), "float32", "float32", "m", "-", "gap error: gap_m - desired gap at the ego's speed (protocol gap policy)"),
    FieldSpec("e_lat_m", (), "float32", "float32", "m", "-", "signed lateral offset of the ego rear axle from the lead's driven path, + = left of it"),
    FieldSpec("camera_jitter_rad", (3,), "float32", "float32", "rad", "camera mount",
              "camera vibration (roll, pitch, yaw) added to the mount for this frame"),
    FieldSpec("lead_visible_px", (), "int32", "int32", "px", "camera", "number of lead-mask pixels (instance_id == 1)"),
)

IMAGE_NAMES = tuple(f.name for f in IMAGE_FIELDS)
VECTOR_NAMES = tuple(f.name for f in VECTOR_FIELDS)
METADATA_NAMES = ("episode_id", "scenario", "seed", "split", "tags", "conditions", "spec", "camera", "dt_s",
                  "generator_version")
SPLITS = ("train", "test")


@dataclass
class EpisodeRecord:
    """One episode as the generator hands it over (N frames of H x W pixels).

    All world poses are (x_m, y_m, yaw_rad); the ego frame is ISO 8855 (x forward, y left, rear-axle
    origin). See :data:`IMAGE_FIELDS` and :data:`VECTOR_FIELDS` for every array's meaning.
    """

    # metadata
    episode_id: int
    scenario: str
    seed: int
    split: str  # "train" / "test"
    tags: list
    conditions: dict  # JSON-able
    spec: dict  # JSON-able scenario description
    camera: dict  # JSON-able: calib_results_txt, max_incidence_deg, mount, image_size
    dt_s: float  # time between recorded frames
    generator_version: str
    # images
    rgb: np.ndarray  # (N, H, W, 3) uint8
    depth_m: np.ndarray  # (N, H, W) float32
    instance_id: np.ndarray  # (N, H, W) int32
    cls: np.ndarray  # (N, H, W) uint8
    # per-frame vectors
    t_s: np.ndarray
    ego_pose_world: np.ndarray
    ego_speed_mps: np.ndarray
    ego_accel_mps2: np.ndarray
    ego_steer_rad: np.ndarray
    odom_pose: np.ndarray
    odom_speed_mps: np.ndarray
    odom_yaw_rate_radps: np.ndarray
    lead_pose_world: np.ndarray
    lead_pose_ego: np.ndarray
    lead_speed_mps: np.ndarray
    lead_accel_mps2: np.ndarray
    waypoints_ego: np.ndarray
    command_expert: np.ndarray
    command_executed: np.ndarray
    gap_m: np.ndarray
    e_long_m: np.ndarray
    e_lat_m: np.ndarray
    camera_jitter_rad: np.ndarray
    lead_visible_px: np.ndarray

    @property
    def n_frames(self) -> int:
        return int(np.shape(self.rgb)[0])

    @property
    def image_hw(self) -> tuple[int, int]:
        s = np.shape(self.rgb)
        return int(s[1]), int(s[2])

    def select_frames(self, indices) -> "EpisodeRecord":
        """A copy with only the frames ``indices`` (metadata unchanged)."""
        idx = np.asarray(indices, dtype=np.int64)
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        for name in IMAGE_NAMES + VECTOR_NAMES:
            kw[name] = np.asarray(kw[name])[idx]
        return EpisodeRecord(**kw)

    def problems(self) -> list[str]:
        """What keeps this record from being written (empty when it is valid)."""
        out: list[str] = []
        if not isinstance(self.episode_id, (int, np.integer)) or int(self.episode_id) < 0:
            out.append(f"metadata: episode_id must be a non-negative int, got {self.episode_id!r}")
        if self.split not in SPLITS:
            out.append(f"metadata: split must be one of {SPLITS}, got {self.split!r}")
        if not isinstance(self.scenario, str) or not self.scenario:
            out.append("metadata: scenario must be a non-empty string")
        if not (isinstance(self.dt_s, (int, float, np.floating)) and math.isfinite(self.dt_s) and self.dt_s > 0):
            out.append(f"metadata: dt_s must be a positive number, got {self.dt_s!r}")
        if not isinstance(self.tags, (list, tuple)) or not all(isinstance(t, str) for t in self.tags):
            out.append("metadata: tags must be a list of strings")
        for name in ("conditions", "spec", "camera"):
            try:
                to_json(getattr(self, name))
            except (TypeError, ValueError) as exc:
                out.append(f"metadata: {name} is not JSON-able ({exc})")
        rgb = np.asarray(self.rgb)
        if rgb.ndim != 4 or rgb.shape[-1] != 3 or rgb.shape[0] < 1:
            return out + [f"shape: rgb must be (N>=1, H, W, 3), got {rgb.shape}"]
        n, h, w = rgb.shape[:3]
        for spec in IMAGE_FIELDS + VECTOR_FIELDS:
            arr = np.asarray(getattr(self, spec.name))
            want = spec.concrete_shape(n, h, w)
            if arr.shape != want:
                out.append(f"shape: {spec.name} must be {want}, got {arr.shape}")
                continue
            if spec.name == "rgb" and arr.dtype != np.uint8:
                out.append(f"dtype: rgb must be uint8, got {arr.dtype}")
            elif spec in VECTOR_FIELDS and not np.all(np.isfinite(arr)):
                bad = np.argwhere(~np.isfinite(arr.reshape(n, -1)).all(1)).ravel()
                out.append(f"non_finite: {spec.name} has NaN/inf at frames {bad[:5].tolist()}")
        if out:
            return out
        depth = np.asarray(self.depth_m)
        if np.isnan(depth).any() or (depth < 0).any() or np.isneginf(depth).any():
            out.append("values: depth_m must be >= 0 or +inf (no NaN, no negatives)")
        inst = np.asarray(self.instance_id)
        if inst.min() < 0 or inst.max() >= 65535:
            out.append(f"values: instance_id must lie in [0, 65534], got [{inst.min()}, {inst.max()}]")
        if np.asarray(self.cls).max() >= len(CLASS_NAMES):
            out.append(f"values: cls must be < {len(CLASS_NAMES)}")
        t = np.asarray(self.t_s, np.float64)
        out += timestamp_problems(t, float(self.dt_s))
        return out


def timestamp_problems(t: np.ndarray, dt_s: float) -> list[str]:
    """Strictly increasing times with a constant step ``dt_s``; names missing or repeated frames."""
    if len(t) < 2:
        return []
    d = np.diff(t)
    tol = max(1e-6, 1e-3 * dt_s)
    out = []
    if (d <= 0).any():
        i = int(np.argmax(d <= 0))
        out.append(f"timestamps: not strictly increasing (t[{i + 1}] = {t[i + 1]:.6g} s after t[{i}] = {t[i]:.6g} s)")
        return out
    bad = np.nonzero(np.abs(d - dt_s) > tol)[0]
    if len(bad):
        parts = []
        for i in bad[:3]:
            k = d[i] / dt_s
            if abs(k - round(k)) <= 1e-3 * max(k, 1.0) and round(k) >= 2:
                parts.append(f"{round(k) - 1} missing frame(s) between frames {i} and {i + 1} "
                             f"(step {d[i]:.6g} s, expected {dt_s:.6g} s)")
            else:
                parts.append(f"step {d[i]:.6g} s between frames {i} and {i + 1} (expected {dt_s:.6g} s)")
        more = f" ({len(bad)} irregular steps in all)" if len(bad) > 3 else ""
        out.append("timestamps: not uniform: " + "; ".join(parts) + more)
    return out


def _json_default(obj: Any):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (set, frozenset)):
        return sorted(obj)
    if hasattr(obj, "__dataclass_fields__"):
        return {f.name: getattr(obj, f.name) for f in fields(obj)}
    raise TypeError(f"{type(obj).__name__} is not JSON-able")


def to_json(obj) -> str:
    """Canonical JSON text (sorted keys, no NaN) of metadata; numpy scalars/arrays become numbers/lists."""
    return json.dumps(obj, sort_keys=True, allow_nan=False, default=_json_default, separators=(",", ":"))


def default_camera_dict(image_size: tuple[int, int] = (384, 224)) -> dict:
    """The ``camera`` metadata of the project's default sensor and mount, at ``image_size`` (W, H)."""
    import yaml

    from ..camera.default import DEFAULT_CALIB_PATH, DEFAULT_CAMERA_PATH

    spec = yaml.safe_load(DEFAULT_CAMERA_PATH.read_text())
    return {"calib_results_txt": DEFAULT_CALIB_PATH.read_text(encoding="utf-8"),
            "max_incidence_deg": float(spec["max_incidence_deg"]),
            "mount": {k: float(v) for k, v in spec["mount"].items()},
            "image_size": [int(image_size[0]), int(image_size[1])]}


def synthetic_record(episode_id: int = 0, n: int = 6, height: int = 48, width: int = 64, seed: int = 0,
                     split: str = "train", dt_s: float = 0.1, scenario: str = "synthetic",
                     camera: dict | None = None) -> EpisodeRecord:
    """A small, self-consistent record for tests and examples (no simulator needed).

    The image has a black corner region outside an elliptic "lens circle" (depth 0, class 0), sky
    in the upper part (depth inf), ground below with depth growing towards the horizon, a lead car
    box (instance 1, class 4) and one other object (instance 2, class 5) moving across the frames.
    The ego drives straight at 5 m/s, the lead 8 m ahead.
    """
    rng = np.random.default_rng(seed)
    h, w = height, width
    vv, uu = np.mgrid[0:h, 0:w].astype(np.float32)
    inside = ((uu - w / 2 + 0.5) / (0.56 * w)) ** 2 + ((vv - h / 2 + 0.5) / (0.56 * h)) ** 2 <= 1.0
    horizon = 0.45 * h
    sky = vv < horizon
    ground_depth = np.float32(1.6 * h) / np.maximum(vv - horizon + 1.0, 1.0) + 1.0
    rgb = np.zeros((n, h, w, 3), np.uint8)
    depth = np.zeros((n, h, w), np.float32)
    inst = np.zeros((n, h, w), np.int32)
    cls = np.zeros((n, h, w), np.uint8)
    for i in range(n):
        d = np.where(sky, np.inf, ground_depth).astype(np.float32)
        c = np.where(sky, 1, 2).astype(np.uint8)
        im = np.where(sky[..., None], np.array([150, 185, 230], np.uint8), np.array([95, 95, 100], np.uint8))
        im = (im + rng.integers(0, 12, size=(h, w, 3))).astype(np.uint8)
        ids = np.zeros((h, w), np.int32)
        # the lead: a box around the image centre, drifting one pixel per frame
        u0, v0 = int(0.40 * w) + i % 4, int(0.40 * h)
        box = (uu >= u0) & (uu < u0 + max(2, w // 6)) & (vv >= v0) & (vv < v0 + max(2, h // 6))
        ids[box], c[box], d[box] = 1, 4, 8.0 + 0.05 * i
        im[box] = (200, 30, 30)
        # another vehicle on the left
        u1 = int(0.15 * w) + i
        other = (uu >= u1) & (uu < u1 + max(2, w // 10)) & (vv >= int(0.5 * h)) & (vv < int(0.62 * h))
        ids[other], c[other], d[other] = 2, 5, 12.5
        im[other] = (40, 60, 200)
        im[~inside], d[~inside], ids[~inside], c[~inside] = 0, 0.0, 0, 0
        rgb[i], depth[i], inst[i], cls[i] = im, d, ids, c
    t = np.arange(n, dtype=np.float64) * dt_s
    v = np.full(n, 5.0)
    x = 5.0 * t
    zeros = np.zeros(n)
    ego = np.stack([x, zeros, zeros], 1)
    lead = np.stack([x + 8.0 + 3.6, zeros + 0.05 * np.sin(t), zeros], 1)
    tau = WAYPOINT_SPACING_S * np.arange(1, N_WAYPOINTS + 1)
    wp = np.stack([np.broadcast_to(5.0 * tau, (n, N_WAYPOINTS)), np.broadcast_to(0.02 * tau ** 2, (n, N_WAYPOINTS))], -1)
    lead_ego = lead - ego
    return EpisodeRecord(
        episode_id=int(episode_id), scenario=scenario, seed=int(seed), split=split,
        tags=["synthetic", "straight"], conditions={"time_of_day": "day", "rain": 0.0},
        spec={"kind": "synthetic", "length_m": 100.0}, camera=camera or default_camera_dict((w, h)),
        dt_s=float(dt_s), generator_version="test",
        rgb=rgb, depth_m=depth, instance_id=inst, cls=cls,
        t_s=t, ego_pose_world=ego, ego_speed_mps=v.astype(np.float32), ego_accel_mps2=np.zeros(n, np.float32),
        ego_steer_rad=np.zeros(n, np.float32), odom_pose=ego + np.stack([0.01 * t, 0.002 * t, 0.001 * t], 1),
        odom_speed_mps=(v + rng.normal(0, 0.02, n)).astype(np.float32),
        odom_yaw_rate_radps=rng.normal(0, 0.001, n).astype(np.float32), lead_pose_world=lead,
        lead_pose_ego=lead_ego.astype(np.float32), lead_speed_mps=v.astype(np.float32),
        lead_accel_mps2=np.zeros(n, np.float32), waypoints_ego=wp.astype(np.float32),
        command_expert=np.zeros((n, 2), np.float32), command_executed=np.zeros((n, 2), np.float32),
        gap_m=np.full(n, 8.0, np.float32), e_long_m=np.zeros(n, np.float32),
        e_lat_m=(0.05 * np.sin(t)).astype(np.float32), camera_jitter_rad=rng.normal(0, 1e-3, (n, 3)).astype(np.float32),
        lead_visible_px=(inst == LEAD_INSTANCE_ID).reshape(n, -1).sum(1).astype(np.int32),
    )
