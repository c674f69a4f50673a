"""The rule-based baseline of ``shared/EVALUATION.md``: simulated sensors, a rule planner, MPC control.

What it may know (it is "privileged" only to simulate its sensors):

* **Lead position** from a camera+radar-like sensor: the true pose of the lead's reference point
  relative to the ego (``relative_pose(ego, lead)`` of ``obs.privileged``) plus white Gaussian
  noise, ``position_std_m`` (0.15 m) on each axis and ``yaw_std_rad`` on the heading, from a
  generator seeded at every :meth:`RuleBasedAgent.reset` (so an episode replays exactly).
* **Lead speed** from V2V: the lead's true speed. Its acceleration is the difference of two
  consecutive V2V speeds; its travelled distance ``s_lead`` their trapezoidal integral.
* **Ego motion** from the odometry of every agent (``obs.odometry``: wheel speed and gyro
  readings), dead-reckoned by the agent with the wheel-speed scale error (learnt by the gap filter)
  and the gyro bias (the low-passed difference of the gyro and the kinematic yaw rate
  ``v tan(steer) / L``) calibrated out; ``calibrate_odometry=False`` takes the odometry's own
  integrated pose instead. Its actuators it knows from the commands it gave (the documented lag).

It never reads the lead's driven path or route, nor the ego's true pose or speed.

Pipeline per step:

1. **Trail**: each noisy lead position is stored in the odometry frame with the lead's travelled
   distance ``s_lead``. The path is a Gaussian-kernel local quadratic regression of ``x(s)`` and
   ``y(s)`` over the samples of the last ``trail_keep_m`` (``smooth_sigma_m`` wide): unbiased on
   circles, noise averaged over many samples. Headings come from the fit's slope, the curvature
   from the slope of the heading, smoothed again over ``curvature_sigma_m`` and clipped to what
   the steering can do (so 0.15 m noise gives curvature noise of about 1e-3 1/m where the ego
   drives). The trail is expressed in the current ego frame through the dead-reckoned pose and
   extended straight beyond the lead. At the first step (no trail yet) it is seeded with the
   straight line from behind the ego to the lead.
2. **Rule planner**: the gap (EVALUATION.md: along the path, front bumper to rear bumper) is
   measured from the current lead position alone, as its distance from the front bumper times the
   trail's arc/chord ratio between the two, less the rear overhang, so dead-reckoning errors do
   not enter it; a Kalman filter (:class:`GapFilter`) fuses it with the relative speed (V2V minus
   wheel speed) and learns the wheel-speed scale error. The speed plan is a roll-out of the gap
   law (:func:`~fisheye_follow.control.longitudinal.gap_policy_accel`, jerk-limited like the
   expert, the lead's acceleration fading) over the MPC horizon; the path plan is the trail.
3. **MPC** (:class:`~fisheye_follow.control.mpc.FollowingMpc`, OSQP): tracks the trail and the speed
   plan from the state the next command will meet (the ego predicted over the one-frame latency
   with the pending command). Safety brakes and holding at standstill of the gap law bound the
   MPC's acceleration from above. If OSQP fails, pure pursuit on the trail and the gap law drive
   instead (counted in :attr:`RuleBasedAgent.fallbacks`).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..control.longitudinal import GapControllerGains, advance_gap, gap_policy_accel, jerk_limited
from ..control.mpc import FollowingMpc, MpcConfig
from ..control.pure_pursuit import lookahead_m, pure_pursuit_steer, target_on_path
from ..protocol import ACTUATOR_LIMITS, DT_S, EGO_CAR, FOLLOWING_POLICY, LEAD_CAR
from ..sim.odometry import inverse_transform_points, relative_pose, transform_points
from ..sim.path import Polyline, wrap_angle
from ..sim.vehicle_dynamics import N_SUBSTEPS, Command, rate_limited_lag
from .base import Observation, PrivilegedInfo


# =============================================================================== sensors
@dataclass(frozen=True)
class LeadSensorNoise:
    """Errors of the simulated lead sensor (one standard deviation each)."""

    position_std_m: float = 0.15  # on x and on y of the lead's position in the ego frame
    yaw_std_rad: float = 0.02  # on the lead's relative heading


class LeadSensor:
    """Camera+radar-like lead pose and V2V lead speed, from the privileged ground truth.

    :meth:`measure` returns ``(x_m, y_m, yaw_rad)`` of the lead in the ego frame (noisy) and the
    lead's speed (exact). The generator is re-seeded by :meth:`reset`.
    """

    def __init__(self, noise: LeadSensorNoise = LeadSensorNoise(), seed: int = 0):
        self.noise = noise
        self.seed = int(seed)
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.seed)

    def measure(self, p: PrivilegedInfo) -> tuple[tuple[float, float, float], float]:
        x, y, yaw = relative_pose(p.ego.pose, p.lead.pose)
        zx, zy, zyaw = self._rng.standard_normal(3)
        n = self.noise
        pose = (x + n.position_std_m * float(zx), y + n.position_std_m * float(zy),
                float(wrap_angle(yaw + n.yaw_std_rad * float(zyaw))))
        return pose, float(p.lead.v_mps)


# =============================================================================== the trail
def local_quadratic_fit(s_samples: np.ndarray, xy_samples: np.ndarray, s_query: np.ndarray, sigma_m: float,
                        ridge: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Gaussian-kernel local quadratic regression of ``xy(s)``.

    Args:
        s_samples: ``(n,)`` parameter of each sample (m), any order, repeats allowed.
        xy_samples: ``(n, 2)`` positions (m).
        s_query: ``(m,)`` where to evaluate.
        sigma_m: kernel standard deviation (m); samples beyond 3 sigma are ignored.
        ridge: Tikhonov term on the slope and curvature coefficients (relative to the kernel mass),
            which keeps one-sided windows at the ends well conditioned.
    Returns:
        ``(xy (m, 2), dxy_ds (m, 2))``: the fitted positions and their derivatives along ``s``.
    """
    d = (s_samples[None, :] - s_query[:, None]) / sigma_m  # (m, n)
    w = np.exp(-0.5 * d * d) * (np.abs(d) < 3.0)
    d2 = d * d
    mom = [w.sum(1), (w * d).sum(1), (w * d2).sum(1), (w * d2 * d).sum(1), (w * d2 * d2).sum(1)]
    m = np.empty((len(s_query), 3, 3))
    for i in range(3):
        for j in range(3):
            m[:, i, j] = mom[i + j]
    reg = ridge * (mom[0] + 1e-9)
    m[:, 1, 1] += reg
    m[:, 2, 2] += reg
    m[:, 0, 0] += 1e-9
    wd = [w, w * d, w * d2]
    rhs = np.stack([np.stack([wk @ xy_samples[:, 0], wk @ xy_samples[:, 1]], -1) for wk in wd], 1)  # (m, 3, 2)
    coef = np.linalg.solve(m, rhs)
    return coef[:, 0, :], coef[:, 1, :] / sigma_m


def gaussian_smooth(values: np.ndarray, step_m: float, sigma_m: float) -> np.ndarray:
    """Normalised Gaussian smoothing of values on a uniform grid (edges use what is there)."""
    values = np.asarray(values, float)
    half = max(1, int(math.ceil(3.0 * sigma_m / step_m)))
    k = np.exp(-0.5 * (np.arange(-half, half + 1) * step_m / sigma_m) ** 2)
    n = len(values)
    num = np.convolve(values, k, mode="full")[half:half + n]
    den = np.convolve(np.ones(n), k, mode="full")[half:half + n]
    return num / den


@dataclass
class TrailPath:
    """The estimated lead path in the current ego frame, on a grid of the lead's travelled distance.

    Attributes:
        s: ``(M,)`` lead travelled distance of each point (m, increasing); beyond the lead's current
            distance the path is a straight extension.
        xy: ``(M, 2)`` points (m) in the ego frame.
        heading: ``(M,)`` tangent heading (rad, unwrapped) in the ego frame.
        kappa: ``(M,)`` curvature (1/m, left positive).
        s_lead: the lead's travelled distance now (m).
    """

    s: np.ndarray
    xy: np.ndarray
    heading: np.ndarray
    kappa: np.ndarray
    s_lead: float

    def __post_init__(self):
        seg = np.maximum(np.linalg.norm(np.diff(self.xy, axis=0), axis=1), 1e-9)
        self._poly = Polyline(self.xy, np.concatenate([[0.0], np.cumsum(seg)]))

    def project(self, point_xy, s_near: float | None = None, back_m: float = 5.0,
                ahead_m: float = 10.0) -> tuple[float, float]:
        """``(s, lateral)`` of a point ``(2,)`` in the ego frame: the lead distance of the closest path
        point (extrapolated along the end segments) and the signed offset, positive left of the path.
        With ``s_near`` only the part ``[s_near - back_m, s_near + ahead_m]`` is searched (so a path
        that loops back close to itself cannot capture the point)."""
        a = self._poly.s
        lo = hi = None
        if s_near is not None:
            lo = float(np.interp(s_near - back_m, self.s, a))
            hi = float(np.interp(s_near + ahead_m, self.s, a))
        arc, lat = self._poly.project(np.asarray(point_xy, float), lo, hi)
        arc = float(arc)
        if arc <= 0.0:
            s = self.s[0] + arc * (self.s[1] - self.s[0]) / (a[1] - a[0])
        elif arc >= a[-1]:
            s = self.s[-1] + (arc - a[-1]) * (self.s[-1] - self.s[-2]) / (a[-1] - a[-2])
        else:
            s = float(np.interp(arc, a, self.s))
        return float(s), float(lat)

    def heading_at(self, s):
        return np.interp(s, self.s, self.heading)

    def arc_chord_ratio(self, s_from: float, s_to: float) -> float:
        """Length along the path between two of its points over their straight distance (>= 1)."""
        if not s_to - s_from > 0.5:
            return 1.0
        q = np.linspace(s_from, s_to, 16)
        pts = np.stack([np.interp(q, self.s, self.xy[:, 0]), np.interp(q, self.s, self.xy[:, 1])], axis=1)
        arc = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
        chord = float(np.hypot(*(pts[-1] - pts[0])))
        return max(1.0, arc / chord) if chord > 1e-6 else 1.0

    def kappa_at(self, s):
        return np.interp(s, self.s, self.kappa)


class LeadTrail:
    """Noisy lead positions in the odometry frame, tagged with the lead's travelled distance."""

    def __init__(self, keep_m: float = 35.0, max_samples: int = 4000):
        self.keep_m = float(keep_m)
        self.max_samples = int(max_samples)
        self.reset()

    def reset(self) -> None:
        self._s: deque[float] = deque()
        self._xy: deque[tuple[float, float]] = deque()

    def __len__(self) -> int:
        return len(self._s)

    def add(self, s_lead: float, xy_odom) -> None:
        self._s.append(float(s_lead))
        self._xy.append((float(xy_odom[0]), float(xy_odom[1])))
        while len(self._s) > self.max_samples or (len(self._s) > 2 and self._s[0] < s_lead - self.keep_m):
            self._s.popleft()
            self._xy.popleft()

    def seed_line(self, s_lead: float, from_xy_odom, to_xy_odom, spacing_m: float = 0.25) -> None:
        """Samples on the straight line from ``from`` to ``to`` (the lead), ``to`` at ``s_lead``."""
        a, b = np.asarray(from_xy_odom, float), np.asarray(to_xy_odom, float)
        length = float(np.hypot(*(b - a)))
        n = max(2, int(length / spacing_m) + 1)
        for f in np.linspace(0.0, 1.0, n)[:-1]:
            self.add(s_lead - (1.0 - f) * length, a + f * (b - a))

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        return np.fromiter(self._s, float, len(self._s)), np.array(self._xy, float).reshape(-1, 2)


# =============================================================================== gap filter
class GapFilter:
    """Kalman filter of the gap and of the wheel-speed scale error.

    State ``(gap_m, eps)``: the bumper-to-bumper gap and the relative over-reading of the ego's
    wheel speed (``v_true = v_meas (1 - eps)``; the odometry's scale error, about 0.5 %). The gap
    changes with the relative speed, ``gap' = v_lead - v_meas (1 - eps)``, with the lead's speed
    exact (V2V); each step measures the gap from the current lead position (no dead reckoning), so
    over a few seconds of driving the filter learns ``eps`` and the gap law sees the true relative
    speed instead of a biased one (which would hold a gap error of ``eps v / k_gap``).
    """

    def __init__(self, meas_std_m: float = 0.15, gap_walk_m_per_sqrt_s: float = 0.05,
                 eps_std: float = 0.01, eps_walk_per_sqrt_s: float = 1e-4):
        self.r = meas_std_m ** 2
        self.q = np.diag([gap_walk_m_per_sqrt_s ** 2, eps_walk_per_sqrt_s ** 2])
        self.eps_std = eps_std
        self.reset()

    def reset(self) -> None:
        self.x: np.ndarray | None = None
        self.p = np.diag([self.r, self.eps_std ** 2])

    @property
    def gap_m(self) -> float:
        return float(self.x[0])

    @property
    def speed_scale_error(self) -> float:
        return float(self.x[1])

    def true_speed(self, v_meas: float) -> float:
        return v_meas * (1.0 - (0.0 if self.x is None else float(self.x[1])))

    def update(self, gap_meas: float, v_lead_mean: float, v_meas_mean: float, dt: float) -> float:
        """Predict over ``dt`` with the mean speeds of the period, then take ``gap_meas``; returns the gap."""
        if self.x is None:
            self.x = np.array([gap_meas, 0.0])
            return self.gap_m
        f = np.array([[1.0, v_meas_mean * dt], [0.0, 1.0]])
        self.x = np.array([self.x[0] + (v_lead_mean - v_meas_mean * (1.0 - self.x[1])) * dt, self.x[1]])
        self.p = f @ self.p @ f.T + self.q * dt
        k = self.p[:, 0] / (self.p[0, 0] + self.r)
        self.x = self.x + k * (gap_meas - self.x[0])
        self.p = self.p - np.outer(k, self.p[0])
        self.x[1] = float(np.clip(self.x[1], -0.05, 0.05))
        return self.gap_m


# =============================================================================== the agent
@dataclass(frozen=True)
class RuleBasedConfig:
    sensor: LeadSensorNoise = LeadSensorNoise()
    sensor_seed: int = 0
    trail_keep_m: float = 35.0  # lead distance kept in the trail (covers the ego and a margin behind it)
    grid_step_m: float = 0.25  # spacing of the path grid
    smooth_sigma_m: float = 2.0  # kernel of the position fit (larger: smoother steering, more cut curvature steps)
    curvature_sigma_m: float = 3.0  # extra smoothing of the curvature
    extend_m: float = 15.0  # straight extension beyond the lead
    seed_behind_m: float = 5.0  # the first step's seed line starts this far behind the ego
    lead_accel_fade_s: float = 1.0  # time constant of the lead's acceleration in the speed plan
    # dead reckoning: True integrates the odometry's speed and yaw-rate readings with the wheel-speed
    # scale (from the gap filter) and the gyro bias (from the kinematic yaw rate) calibrated out;
    # False takes the odometry's own integrated pose
    calibrate_odometry: bool = True
    gyro_bias_time_constant_s: float = 5.0
    gains: GapControllerGains = GapControllerGains()
    mpc: MpcConfig = MpcConfig()


class RuleBasedAgent:
    """Rule-based path and gap planner with MPC control; see the module docstring."""

    name = "rule-based"
    privileged = True  # only to simulate its lead sensor and V2V (see the module docstring)

    def __init__(self, config: RuleBasedConfig = RuleBasedConfig()):
        self.cfg = config
        self.sensor = LeadSensor(config.sensor, config.sensor_seed)
        self.trail = LeadTrail(config.trail_keep_m)
        self.mpc = FollowingMpc(config.mpc)
        self.gap_filter = GapFilter(meas_std_m=config.sensor.position_std_m)
        self._fade = math.exp(-DT_S / config.lead_accel_fade_s)
        self.reset()

    def seed_episode(self, seed: int) -> None:
        """Draw this episode's sensor noise from ``sensor_seed + seed`` (the benchmark calls this with
        the scenario seed before :meth:`reset`, so seeds differ in the noise too, and replay exactly)."""
        self.sensor.seed = int(self.cfg.sensor_seed) + int(seed)

    def reset(self) -> None:
        self.sensor.reset()
        self.trail.reset()
        self.mpc.reset()
        lim = ACTUATOR_LIMITS
        self._fifo: deque[Command] = deque([Command(0.0, 0.0)] * lim.latency_frames)
        self._acting: Command | None = None  # the command that acted during the last period
        self._act_accel = 0.0  # estimated actuator outputs (from the commands and the lag model)
        self._act_steer = 0.0
        self._last_cmd = Command(0.0, 0.0)
        self._s_lead = 0.0
        self._v_lead_prev: float | None = None
        self._v_lead_before: float | None = None
        self.gap_filter.reset()
        self._pose = (0.0, 0.0, 0.0)  # calibrated dead-reckoned pose (odometry frame)
        self._s_ego: float | None = None  # the ego's last position on the trail (lead distance)
        self.gyro_bias_radps = 0.0
        self.fallbacks = 0
        self.steps = 0
        self.last_gap_m = math.nan
        self.last_e_y_m = math.nan
        self.last_path: TrailPath | None = None
        self.last_safety_brake = False

    # ------------------------------------------------------------------ actuator model
    def _advance_actuators(self, accel: float, steer: float, cmd: Command, dt: float) -> tuple[float, float]:
        lim = ACTUATOR_LIMITS
        a_cmd = min(max(cmd.accel_mps2, lim.accel_min_mps2), lim.accel_max_mps2)
        d_cmd = min(max(cmd.steer_rad, -lim.steer_max_rad), lim.steer_max_rad)
        tau = lim.lag_time_constant_s
        accel = a_cmd + (accel - a_cmd) * math.exp(-dt / tau) if tau > 0 else a_cmd
        steer = rate_limited_lag(steer, d_cmd, tau, lim.steer_rate_max_radps, dt)
        return accel, steer

    def _predict(self, v: float, cmd: Command) -> tuple[tuple[float, float, float], float, float, float]:
        """Ego pose (in the current ego frame), speed and actuator outputs after the latency, with
        the commands already given acting (a standing car does not roll back)."""
        x = y = yaw = 0.0
        a, d = self._act_accel, self._act_steer
        h = DT_S / N_SUBSTEPS
        n = N_SUBSTEPS * ACTUATOR_LIMITS.latency_frames
        for _ in range(n):
            a_n, d_n = self._advance_actuators(a, d, cmd, h)
            v_n = max(0.0, v + 0.5 * (a + a_n) * h)
            ds = 0.5 * (v + v_n) * h
            dyaw = ds * math.tan(0.5 * (d + d_n)) / EGO_CAR.wheelbase_m
            x += ds * math.cos(yaw + 0.5 * dyaw)
            y += ds * math.sin(yaw + 0.5 * dyaw)
            yaw += dyaw
            v, a, d = v_n, a_n, d_n
        return (x, y, yaw), v, a, d

    # ------------------------------------------------------------------ ego motion
    def _dead_reckon(self, obs: Observation, steer_mean: float | None) -> tuple[float, float, float]:
        """The ego's pose in the odometry frame now (see ``RuleBasedConfig.calibrate_odometry``).

        The gyro bias is the low-passed difference of the measured yaw rate and the kinematic one,
        ``v tan(steer) / L``, with the steering of the actuator model (at standstill: the reading
        itself). ``steer_mean`` is the mean steering over the last period (None at the first step).
        """
        odo = obs.odometry
        if not self.cfg.calibrate_odometry:
            return odo.pose_odom
        if steer_mean is None:
            return self._pose
        v = self.gap_filter.true_speed(float(odo.speed_mps))
        w_kin = v * math.tan(steer_mean) / EGO_CAR.wheelbase_m
        alpha = DT_S / self.cfg.gyro_bias_time_constant_s
        self.gyro_bias_radps += alpha * (float(odo.yaw_rate_radps) - w_kin - self.gyro_bias_radps)
        ds = v * DT_S
        dyaw = (float(odo.yaw_rate_radps) - self.gyro_bias_radps) * DT_S
        x, y, yaw = self._pose
        half = 0.5 * dyaw
        chord = ds * (math.sin(half) / half if abs(half) > 1e-9 else 1.0)
        self._pose = (x + chord * math.cos(yaw + half), y + chord * math.sin(yaw + half), yaw + dyaw)
        return self._pose

    # ------------------------------------------------------------------ perception
    def _sense(self, obs: Observation, odom) -> tuple[tuple[float, float, float], float, float]:
        p = obs.privileged
        if p is None:
            raise ValueError("the rule-based agent simulates its sensors from PrivilegedInfo")
        lead_rel, v_lead = self.sensor.measure(p)
        self._v_lead_before = self._v_lead_prev
        if self._v_lead_prev is None:
            a_lead = 0.0
        else:
            a_lead = (v_lead - self._v_lead_prev) / DT_S
            self._s_lead += 0.5 * (v_lead + self._v_lead_prev) * DT_S
        self._v_lead_prev = v_lead
        lead_odom = transform_points(odom, np.array(lead_rel[:2]))
        if len(self.trail) == 0:
            behind = transform_points(odom, np.array([-self.cfg.seed_behind_m, 0.0]))
            self.trail.seed_line(self._s_lead, behind, lead_odom)
        self.trail.add(self._s_lead, lead_odom)
        return lead_rel, v_lead, a_lead

    def _path(self, odom_pose) -> TrailPath:
        """The trail fitted and expressed in the current ego frame (see the module docstring)."""
        c = self.cfg
        s_smp, xy_smp = self.trail.arrays()
        s0 = float(s_smp.min())
        n = max(2, int(math.floor((self._s_lead - s0) / c.grid_step_m)) + 1)
        s_grid = self._s_lead - c.grid_step_m * np.arange(n)[::-1]
        xy, dxy = local_quadratic_fit(s_smp, xy_smp, s_grid, c.smooth_sigma_m)
        xy_ego = inverse_transform_points(odom_pose, xy)
        heading = np.unwrap(np.arctan2(dxy[:, 1], dxy[:, 0]) - odom_pose[2])
        kappa = gaussian_smooth(np.gradient(heading, c.grid_step_m), c.grid_step_m, c.curvature_sigma_m) \
            if n > 2 else np.zeros(n)
        k_max = math.tan(ACTUATOR_LIMITS.steer_max_rad) / EGO_CAR.wheelbase_m
        kappa = np.clip(kappa, -k_max, k_max)
        # straight extension beyond the lead, along the fitted end heading
        ext = np.arange(1, int(c.extend_m / c.grid_step_m) + 1) * c.grid_step_m
        h_end = heading[-1]
        xy_ext = xy_ego[-1] + ext[:, None] * np.array([math.cos(h_end), math.sin(h_end)])
        return TrailPath(s=np.concatenate([s_grid, self._s_lead + ext]), xy=np.concatenate([xy_ego, xy_ext]),
                         heading=np.concatenate([heading, np.full(len(ext), h_end)]),
                         kappa=np.concatenate([kappa, np.zeros(len(ext))]), s_lead=self._s_lead)

    # ------------------------------------------------------------------ planning
    def _speed_plan(self, gap: float, v: float, v_lead: float, a_lead: float, pending: Command):
        """Roll out the gap law at DT_S from now; sample it at the MPC's step times from the end of
        the latency. Returns ``(s_ref (N+1,), v_ref (N+1,), a_ref (N,))`` relative to that instant."""
        mc = self.cfg.mpc
        n_lat = ACTUATOR_LIMITS.latency_frames
        sub = max(1, int(round(mc.dt_s / DT_S)))
        n_total = n_lat + sub * mc.horizon
        a_cmd = pending.accel_mps2
        s = 0.0
        ss, vs = [], []
        for k in range(n_total + 1):
            if k >= n_lat and (k - n_lat) % sub == 0:
                ss.append(s)
                vs.append(v)
            if k == n_total:
                break
            if k >= n_lat:
                a_t, safety = gap_policy_accel(gap, v, v_lead, a_lead, FOLLOWING_POLICY, self.cfg.gains)
                a_cmd = a_t if (safety or a_t < a_cmd - 4.0) else jerk_limited(a_cmd, a_t, DT_S,
                                                                              self.cfg.gains.comfort_jerk_mps3)
            v, v_lead, a_lead, gap, ds = advance_gap(v, v_lead, a_lead, gap, a_cmd, DT_S, self._fade)
            s += ds
        s_ref, v_ref = np.asarray(ss) - ss[0], np.asarray(vs)
        a_ref = np.diff(v_ref) / mc.dt_s
        return s_ref, v_ref, a_ref

    # ------------------------------------------------------------------ control
    def step(self, obs: Observation) -> Command:
        c = self.cfg
        lim = ACTUATOR_LIMITS
        steer_mean = None
        if self._acting is not None:  # the actuators during the last period
            steer_before = self._act_steer
            self._act_accel, self._act_steer = self._advance_actuators(self._act_accel, self._act_steer,
                                                                       self._acting, DT_S)
            steer_mean = 0.5 * (steer_before + self._act_steer)
        pending = self._fifo[0] if self._fifo else self._last_cmd
        odom = self._dead_reckon(obs, steer_mean)
        lead_rel, v_lead, a_lead = self._sense(obs, odom)
        v_meas = float(obs.odometry.speed_mps)
        path = self._path(odom)
        self.last_path = path

        # ---- gap: the measured lead position's distance from the front bumper, times the trail's
        # arc/chord ratio between them (on curves), less the rear overhang; then filtered
        bumper = np.array([EGO_CAR.front_bumper_x_m, 0.0])
        chord = float(np.hypot(lead_rel[0] - bumper[0], lead_rel[1] - bumper[1]))
        hint = self._s_ego
        s_bumper = path.project(bumper, None if hint is None else hint + EGO_CAR.front_bumper_x_m)[0]
        gap_meas = chord * path.arc_chord_ratio(s_bumper, path.s_lead) - LEAD_CAR.rear_overhang_m
        v_lead_before = v_lead if self._v_lead_before is None else self._v_lead_before
        # the odometry's speed is the mean over the last period: so is the lead's trapezoid
        gap = self.gap_filter.update(gap_meas, 0.5 * (v_lead + v_lead_before), v_meas, DT_S)
        v_ego = self.gap_filter.true_speed(v_meas)
        if v_ego > 0.0:  # from the period's mean to now
            v_ego = max(0.0, v_ego + 0.5 * DT_S * self._act_accel)
        self.last_gap_m = gap

        # ---- the state the next command meets (after the latency)
        standing = v_meas < 0.05
        pose1, v1, a1, d1 = self._predict(v_ego, pending)
        if standing:
            a1 = max(a1, 0.0)  # a braked standing car: the brake's release is no motion
        s1, e_y = path.project(pose1[:2], hint)
        self._s_ego = s1
        e_psi = float(wrap_angle(pose1[2] - path.heading_at(s1)))
        self.last_e_y_m = e_y

        # ---- rule planner: the gap law's speed plan and its safety bound
        d_lat = lim.latency_frames * DT_S
        gap1 = gap + (v_lead - v_ego) * d_lat
        v_lead1 = max(0.0, v_lead + a_lead * d_lat)
        a_target, safety = gap_policy_accel(gap1, v1, v_lead1, a_lead, FOLLOWING_POLICY, c.gains)
        hold = v_lead1 < 0.05 and v1 < 0.3 and a_target <= -1.0
        self.last_safety_brake = safety
        s_ref, v_ref, a_ref = self._speed_plan(gap, v_ego, v_lead, a_lead, pending)

        # ---- MPC
        mc = c.mpc
        v_mid = np.maximum(0.5 * (v_ref[1:] + v_ref[:-1]), 0.0)
        s_mid = s1 + 0.5 * (s_ref[1:] + s_ref[:-1])
        kappa = path.kappa_at(s_mid)
        x0 = np.array([e_y, e_psi, d1, 0.0, v1, a1])
        u_prev = np.array([self._last_cmd.steer_rad, self._last_cmd.accel_mps2])
        res = self.mpc.solve(x0, kappa, v_mid, s_ref, v_ref, a_ref, u_prev)
        if res.ok:
            steer, accel = res.steer_cmd_rad, res.accel_cmd_mps2
        else:
            self.fallbacks += 1
            path_pred = inverse_transform_points(pose1, path.xy)
            target = target_on_path(path_pred, lookahead_m(v1))
            steer = 0.0 if target is None else pure_pursuit_steer(target, EGO_CAR.wheelbase_m)
            accel = a_target if safety else jerk_limited(self._last_cmd.accel_mps2, a_target, DT_S,
                                                         c.gains.comfort_jerk_mps3)
        if safety or hold:
            accel = min(accel, a_target)
        steer = float(np.clip(steer, -lim.steer_max_rad, lim.steer_max_rad))
        accel = float(np.clip(accel, lim.accel_min_mps2, lim.accel_max_mps2))
        cmd = Command(accel_mps2=accel, steer_rad=steer)
        self._last_cmd = cmd
        if lim.latency_frames > 0:
            self._fifo.append(cmd)
            self._acting = self._fifo.popleft()
        else:
            self._acting = cmd
        self.steps += 1
        return cmd
