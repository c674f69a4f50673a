"""One episode of the world: ego and lead dynamics, road users, odometry, collisions, camera frames.

The loop at every control step (``DT_S``) is::

    obs = sim.reset()
    while not done:
        command = agent.step(obs)          # sees obs.image, obs.odometry (and obs.privileged)
        obs, info, done = sim.step(command)

``step`` advances ego (latency, lag, limits), lead and road users by one period, records the lead's
driven path, updates the odometry, checks collisions and renders the new frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..agents.base import Observation, PrivilegedInfo
from ..camera.default import DEFAULT_IMAGE_SIZE, default_rig
from ..camera.mount import FisheyeRig
from ..protocol import DT_S, EGO_CAR, FOLLOWING_POLICY, LEAD_CAR
from .collision import car_footprint, polygons_overlap
from .ground_raster import GroundRaster
from .lead_driver import DrivenPath, LeadDriver
from .lens_effects import LensEffects, SensorConditions
from .odometry import Odometry, OdometryNoise
from .renderer import LEAD_INSTANCE_ID, LIGHTING_PRESETS, FisheyeRenderer, Frame, Lighting
from .scene_types import InstanceClass, Primitives
from .vehicle_dynamics import Command, VehicleDynamics, VehicleState
from .vehicle_shapes import CAR_PALETTE, CarStyle, car_primitives


@dataclass(frozen=True)
class SimConfig:
    image_size: tuple[int, int] = DEFAULT_IMAGE_SIZE  # (width, height) of the rendered frames
    render: bool = True
    render_every: int = 1  # render one step in k (data generation records every k-th step)
    lens_effects: bool = True
    odometry_noise: OdometryNoise = OdometryNoise()
    max_render_distance_m: float = 120.0


@dataclass
class StepInfo:
    """Ground truth of one step (world frame), for metrics and datasets."""

    t_s: float
    ego: VehicleState
    lead: VehicleState
    gap_m: float
    e_long_m: float
    e_lat_m: float
    collision: str | None
    frame: Frame | None = None
    jitter_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)


def lighting_for(conditions) -> tuple[Lighting, float]:
    """Lighting of a scenario's conditions and the sensor gain that goes with it."""
    tod = getattr(conditions, "time_of_day", "day")
    if tod not in ("day", "dusk", "night"):
        raise ValueError(f"unknown time_of_day {tod!r}")
    base = LIGHTING_PRESETS[tod]
    rain = float(getattr(conditions, "rain", 0.0))
    gain = {"day": 1.0, "dusk": 1.4, "night": 2.2}[tod]
    if rain > 0:
        wetter = LIGHTING_PRESETS["rain"]
        if tod == "day":  # overcast: the rain preset's sky and light
            mix = lambda a, b: tuple((1 - rain) * np.asarray(a) + rain * np.asarray(b))  # noqa: E731
            base = replace(base, sun_rgb=mix(base.sun_rgb, wetter.sun_rgb),
                           ambient_rgb=mix(base.ambient_rgb, wetter.ambient_rgb),
                           horizon_rgb=mix(base.horizon_rgb, wetter.horizon_rgb),
                           zenith_rgb=mix(base.zenith_rgb, wetter.zenith_rgb))
        fog = wetter.fog_m / max(rain, 1e-3)
        base = replace(base, wet=rain, fog_m=min(base.fog_m, fog) if base.fog_m > 0 else fog)
    return base, gain


class Simulation:
    """A closed-loop episode of one :class:`~fisheye_follow.sim.scenario.World`."""

    def __init__(self, world, rig: FisheyeRig | None = None, config: SimConfig = SimConfig()):
        self.world = world
        self.cfg = config
        w, h = config.image_size
        self.rig = (rig or default_rig()).resized(w, h) if (rig is None or rig.camera.size != (w, h)) else rig
        seed = int(world.seed)
        rng = np.random.default_rng(seed + 17)
        colour = CAR_PALETTE[rng.integers(len(CAR_PALETTE))]
        self.lead_style = CarStyle.from_size(LEAD_CAR, tuple(colour.tolist()))
        cond = world.conditions
        self.lighting, gain = lighting_for(cond)
        self.night = getattr(cond, "time_of_day", "day") in ("dusk", "night")
        self.sensor = SensorConditions(rain=float(getattr(cond, "rain", 0.0)),
                                       # the scenario gives it as a fraction of full scale
                                       noise_sigma=255.0 * float(getattr(cond, "noise_sigma", 0.01)),
                                       exposure_jitter=float(getattr(cond, "exposure_jitter", 0.05)),
                                       vibration_deg=float(getattr(cond, "vibration_deg", 0.3)), gain=gain)
        # obstacle footprints: centres and radii once, so the per-step check is one vectorised filter
        polys = list(world.obstacle_footprints)
        self._obs_polys = polys
        self._obs_centre = np.array([p.mean(axis=0) for p in polys]).reshape(-1, 2)
        self._obs_radius = np.array([np.linalg.norm(p - c, axis=1).max() for p, c in zip(polys, self._obs_centre)])
        self.renderer = None
        self.rendering = True  # False: steps skip the camera (a fast-forward no one looks at)
        if config.render:
            self.renderer = FisheyeRenderer(self.rig, GroundRaster(world.ground, seed=seed),
                                            config.max_render_distance_m)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> Observation:
        w = self.world
        self.t = 0.0
        self.steps = 0
        x, y, yaw, v = w.ego_start
        self.ego_dyn = VehicleDynamics(EGO_CAR, initial_state=VehicleState(x, y, yaw, v))
        self.lead_drv = LeadDriver(w.lead_route, w.lead_speed, w.lead_start_s)
        self.lead_drv.reset()
        # the path behind the lead's start is where it came from: the route up to it
        s_back = np.arange(max(0.0, w.lead_start_s - 60.0), w.lead_start_s, 0.25)
        self.driven = DrivenPath(initial_points=w.lead_route.interpolate(s_back) if len(s_back) > 1 else None)
        self.driven.append_state(self.lead_drv.state)
        self.odometry = Odometry(int(w.seed) + 3, self.cfg.odometry_noise)
        self.odometry.reset()  # the first update takes the start state as its reference
        self.lens = None
        if self.renderer is not None:
            rw, rh = self.cfg.image_size
            self.lens = LensEffects(rw, rh, self.renderer.valid, self.sensor, int(w.seed) + 5) \
                if self.cfg.lens_effects else None
        self._lat_hint = None
        self.collision: str | None = None
        self.last_odometry = self.odometry.update(self.ego_dyn.state, DT_S)
        self.last_info = self._info(frame=self._render())
        return self._observation()

    @property
    def ego(self) -> VehicleState:
        return self.ego_dyn.state

    @property
    def lead(self) -> VehicleState:
        return self.lead_drv.state

    @property
    def done(self) -> bool:
        return self.t >= self.world.duration_s - 1e-9 or self.collision is not None

    def privileged(self) -> PrivilegedInfo:
        return PrivilegedInfo(ego=self.ego, lead=self.lead, lead_driven_path=self.driven,
                              lead_route=self.world.lead_route, lead_route_s=self.lead_drv.route_s)

    def _observation(self) -> Observation:
        frame = self.last_info.frame
        return Observation(t_s=self.t, image=None if frame is None else frame.rgb, odometry=self.last_odometry,
                           privileged=self.privileged())

    # ------------------------------------------------------------------ stepping
    def step(self, command: Command) -> tuple[Observation, StepInfo, bool]:
        if self.done:
            raise RuntimeError("the episode is over; call reset()")
        self.ego_dyn.step(command)
        self.lead_drv.step()
        self.t = round((self.steps + 1) * DT_S, 9)
        self.steps += 1
        self.driven.append_state(self.lead)
        self.last_odometry = self.odometry.update(self.ego, DT_S)
        self.collision = self._check_collision()
        self.last_info = self._info(frame=self._render())
        return self._observation(), self.last_info, self.done

    def _info(self, frame) -> StepInfo:
        gap = self.driven.gap_along_path(self.ego, self.lead, EGO_CAR, LEAD_CAR)
        s, lat = self.driven.project((self.ego.x_m, self.ego.y_m), hint_s=self._lat_hint)
        self._lat_hint = s
        jitter = self._last_jitter if frame is not None else (0.0, 0.0, 0.0)
        return StepInfo(t_s=self.t, ego=self.ego, lead=self.lead, gap_m=gap,
                        e_long_m=gap - FOLLOWING_POLICY.desired_gap_m(self.ego.v_mps), e_lat_m=lat,
                        collision=self.collision, frame=frame, jitter_rad=jitter)

    def _check_collision(self) -> str | None:
        ego_poly = car_footprint(self.ego.x_m, self.ego.y_m, self.ego.yaw_rad, EGO_CAR)
        ex, ey = self.ego.x_m, self.ego.y_m
        lead_poly = car_footprint(self.lead.x_m, self.lead.y_m, self.lead.yaw_rad, LEAD_CAR)
        if polygons_overlap(ego_poly, lead_poly):
            return "lead"
        if len(self._obs_polys):
            near = np.hypot(self._obs_centre[:, 0] - ex, self._obs_centre[:, 1] - ey) < self._obs_radius + 4.0
            for k in np.nonzero(near)[0]:
                if polygons_overlap(ego_poly, self._obs_polys[k]):
                    return f"obstacle {k}"
        for user in self.world.road_users:
            if not user.present_at(self.t):
                continue
            poly = user.footprint_at(self.t)
            c = poly.mean(axis=0)
            if math.hypot(c[0] - ex, c[1] - ey) < 15.0 and polygons_overlap(ego_poly, poly):
                return f"{user.kind} {user.instance_id}"
        return None

    # ------------------------------------------------------------------ camera
    def scene_shapes(self) -> Primitives:
        """Every shape the camera may see now (the ego car excluded)."""
        lead = self.lead
        braking = lead.accel_mps2 < -0.6 or lead.v_mps < 0.05
        parts = [self.world.static_props,
                 car_primitives(lead.x_m, lead.y_m, lead.yaw_rad, self.lead_style, LEAD_INSTANCE_ID,
                                InstanceClass.LEAD, lights_on=self.night, brake_on=braking)]
        ex, ey = self.ego.x_m, self.ego.y_m
        for user in self.world.road_users:
            x, y, _ = user.pose_at(self.t)
            if math.hypot(x - ex, y - ey) < self.cfg.max_render_distance_m:
                parts.append(user.primitives_at(self.t))
        return Primitives.concat(parts)

    def _render(self) -> Frame | None:
        self._last_jitter = (0.0, 0.0, 0.0)
        if self.renderer is None or not self.rendering or self.steps % self.cfg.render_every:
            return None
        jitter = self.lens.camera_jitter() if self.lens is not None else (0.0, 0.0, 0.0)
        self._last_jitter = jitter
        frame = self.renderer.render(self.ego.pose, self.scene_shapes(), self.lighting, jitter)
        if self.lens is not None:
            frame.rgb = self.lens.apply(frame.rgb)
        return frame
