"""The multi-stage baseline's second stage: a planner on the perception's *explicit* outputs.

The planner never sees image features. Its input is what a perception module reports per frame
(the lead's pose in the current ego frame and its speed) plus the ego's odometry speed and yaw rate, and a trail
of the lead's past positions that :class:`LeadTrail` keeps in the odometry frame.

Input features (``PlannerConfig.n_features = 2 * n_trail + 7`` floats; ego frame = ISO 8855 at the
rear-axle centre of the current frame, x forward, y left):

====================  ===========  =================================================================
index                 unit         meaning
====================  ===========  =================================================================
``0 .. 2K-1``         m            the lead's trail, K = ``n_trail`` points ``(x0, y0, x1, y1, ...)``:
                                   point k lies ``k * trail_spacing_m`` of arc length behind the
                                   trail's head (the smoothed current lead position), along the
                                   smoothed polyline of past lead positions. Where the trail is
                                   shorter, it is padded on the straight line from its oldest point
                                   towards the ego's rear axle (and on past it), the path the ego
                                   must have come along.
``2K``                m            trail length actually observed, at most ``(K - 1) * spacing``
                                   (tells real points from padding)
``2K+1, 2K+2, 2K+3``  m, m, rad    the current lead pose (x, y, yaw) as perceived this frame
``2K+4``              m/s          the lead's speed as perceived
``2K+5``              m/s          the ego's speed (wheel odometry)
``2K+6``              rad/s        the ego's yaw rate (odometry gyro), + = turning left
====================  ===========  =================================================================

Output: ``N_WAYPOINTS`` waypoints ``(x, y)`` in m, ``WAYPOINT_DT_S`` apart (0.3 ... 3.0 s), in the
current ego frame: the convention of the expert's plan labels (``waypoints_ego`` of the dataset).

Training (:func:`train_planner`) builds these inputs from the dataset's labels, not its images: the
true lead pose and speed with *simulated perception errors* (:class:`PerceptionNoise`, calibrated
on the e2e network's open-loop errors: about 0.9 m lead position, 9 degrees yaw and 0.7 m/s speed
on the test split), fed frame by frame through the same :class:`LeadTrail` the agent uses online.
The target is the expert's plan. The trail's smoothing and resampling work in seconds and metres,
not frames, so the 10 Hz dataset and the 20 Hz closed loop give inputs of the same meaning.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import torch
from torch import nn

from ..errors import FisheyeFollowError
from ..protocol import N_WAYPOINTS, WAYPOINT_DT_S

PLANNER_FORMAT = "fisheye-follow-planner-1"
#: Where the shipped planner lives (package data); ``load_multi_stage_agent`` defaults to it.
DEFAULT_PLANNER_PATH = Path(__file__).with_name("data") / "multi_stage_planner.pt"


@dataclass(frozen=True)
class PlannerConfig:
    n_trail: int = 8  # trail points
    trail_spacing_m: float = 1.5  # arc length between them
    smooth_window_s: float = 0.6  # the trail's head and points: a line fit over this much history
    keep_step_m: float = 0.5  # a smoothed position joins the trail this far from the last one
    max_trail_points: int = 64  # kept points (>= 32 m at keep_step_m)
    hidden: int = 256
    layers: int = 2  # hidden layers of the MLP
    n_waypoints: int = N_WAYPOINTS
    waypoint_dt_s: float = WAYPOINT_DT_S

    @property
    def n_features(self) -> int:
        return 2 * self.n_trail + 7

    @property
    def mirror_columns(self) -> list[int]:
        """Feature columns that change sign when the scene is mirrored left-right (y and yaw)."""
        k = self.n_trail
        return [2 * i + 1 for i in range(k)] + [2 * k + 2, 2 * k + 3, 2 * k + 6]


def _config_from(d: dict) -> PlannerConfig:
    names = {f.name for f in fields(PlannerConfig)}
    return PlannerConfig(**{k: v for k, v in d.items() if k in names})


# ----------------------------------------------------------------------------------------------
# the trail and the features
# ----------------------------------------------------------------------------------------------
def resample_trail(points: np.ndarray, spacing_m: float, n: int) -> tuple[np.ndarray, float]:
    """``points (M, 2)`` a polyline, newest first, in the ego frame -> ``(n, 2)`` points at arc length
    ``0, spacing, ..., (n-1) spacing`` from the first, and the polyline's length. Beyond its end the
    points continue on the line from its last point towards the origin (the ego's rear axle)."""
    p = np.asarray(points, np.float64).reshape(-1, 2)
    if len(p) > 1:
        seg = np.hypot(*np.diff(p, axis=0).T)
        keep = np.concatenate([[True], seg > 1e-6])
        p, seg = p[keep], seg[seg > 1e-6]
        cum = np.concatenate([[0.0], np.cumsum(seg)])
    else:
        cum = np.zeros(1)
    length = float(cum[-1])
    s = np.arange(n) * spacing_m
    out = np.empty((n, 2))
    inside = s <= length
    if len(p) > 1:
        out[inside, 0] = np.interp(s[inside], cum, p[:, 0])
        out[inside, 1] = np.interp(s[inside], cum, p[:, 1])
    else:
        out[inside] = p[0]
    if not inside.all():
        last = p[-1]
        d = float(np.hypot(*last))
        if d > 0.5:
            u = -last / d
        elif len(p) > 1:
            u = (p[-1] - p[-2]) / max(float(np.hypot(*(p[-1] - p[-2]))), 1e-9)
        else:
            u = np.array([-1.0, 0.0])
        out[~inside] = last + (s[~inside] - length)[:, None] * u
    return out, length


def _ego_to_odom(odom_pose, xy_ego) -> tuple[float, float]:
    """A point ``(x, y)`` in the ego frame of ``odom_pose`` ``(x, y, yaw)``, in the odometry frame."""
    ox, oy, oth = (float(v) for v in odom_pose)
    lx, ly = float(xy_ego[0]), float(xy_ego[1])
    c, s = math.cos(oth), math.sin(oth)
    return ox + c * lx - s * ly, oy + s * lx + c * ly


class LeadTrail:
    """The lead's past positions, as perceived, in the odometry frame.

    :meth:`add` takes one perceived lead position per frame (only frames where the lead is seen).
    Over the last ``smooth_window_s`` seconds a straight-line fit in time gives a smoothed position
    at the window's mean time (which joins the trail once it is ``keep_step_m`` from the trail's
    last point: a standing lead's jitter does not grow the trail) and the trail's head, the fit at
    the current time. :meth:`features` re-expresses the trail in the current ego frame (odometry is
    accurate over the trail's few seconds) and builds the planner's input vector.
    """

    def __init__(self, cfg: PlannerConfig = PlannerConfig()):
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        self._recent: deque[tuple[float, float, float]] = deque()  # (t, x, y) odometry frame
        self._kept: list[tuple[float, float]] = []  # smoothed (x, y), oldest first
        self._fit: tuple[float, float, float, float, float] | None = None  # (t, x, y, vx, vy) of the last line fit

    def __len__(self) -> int:
        return len(self._kept)

    def add(self, t_s: float, odom_pose, lead_xy_ego) -> None:
        """One perceived lead position ``(x, y)`` in the ego frame of odometry pose ``odom_pose``."""
        px, py = _ego_to_odom(odom_pose, lead_xy_ego)
        if not all(math.isfinite(v) for v in (t_s, px, py)):
            return
        rec = self._recent
        if rec and t_s <= rec[-1][0]:  # time went backwards (a reset the caller missed): start over
            rec.clear()
        rec.append((t_s, px, py))
        while rec[0][0] < t_s - self.cfg.smooth_window_s - 1e-9:
            rec.popleft()
        if len(rec) >= 3:
            a = np.asarray(rec)
            tm, xm, ym = a.mean(0)
            dt = a[:, 0] - tm
            var = float(dt @ dt)
            vx = float(dt @ (a[:, 1] - xm)) / var if var > 1e-9 else 0.0
            vy = float(dt @ (a[:, 2] - ym)) / var if var > 1e-9 else 0.0
            centre = (float(xm), float(ym))
            self._fit = (float(tm), centre[0], centre[1], vx, vy)
        else:
            centre = (sum(r[1] for r in rec) / len(rec), sum(r[2] for r in rec) / len(rec))
            self._fit = (t_s, px, py, 0.0, 0.0)
        kept = self._kept
        if not kept or math.hypot(centre[0] - kept[-1][0], centre[1] - kept[-1][1]) >= self.cfg.keep_step_m:
            kept.append(centre)
            if len(kept) > self.cfg.max_trail_points:
                del kept[0]

    def _fit_xy(self, t_s: float) -> tuple[float, float]:
        """Where the last line fit (with fewer than three positions: the last position) puts the lead at
        ``t_s``, odometry frame; the trail's head is it at the last position's time."""
        tm, x, y, vx, vy = self._fit
        return x + vx * (t_s - tm), y + vy * (t_s - tm)

    def off_fit_m(self, t_s: float, odom_pose, lead_xy_ego) -> float | None:
        """How far (m) a lead position ``(x, y)`` in the ego frame of ``odom_pose`` lies from where the last
        line fit puts the lead at ``t_s``; None when nothing was added."""
        if self._fit is None:
            return None
        px, py = _ego_to_odom(odom_pose, lead_xy_ego)
        fx, fy = self._fit_xy(t_s)
        return math.hypot(px - fx, py - fy)

    def trail_ego(self, odom_pose) -> np.ndarray:
        """The polyline (head first, then the kept points newest first) in the ego frame of ``odom_pose``,
        ``(M, 2)``; empty when nothing was added."""
        if self._fit is None:
            return np.zeros((0, 2))
        pts = np.asarray([self._fit_xy(self._recent[-1][0])] + self._kept[::-1], np.float64)
        ox, oy, oth = (float(v) for v in odom_pose)
        c, s = math.cos(oth), math.sin(oth)
        dx, dy = pts[:, 0] - ox, pts[:, 1] - oy
        return np.stack([c * dx + s * dy, -s * dx + c * dy], 1)

    def features(self, odom_pose, lead_pose_ego, lead_speed_mps: float, ego_speed_mps: float,
                 ego_yaw_rate_radps: float = 0.0) -> np.ndarray:
        """The planner's input ``(n_features,)`` float32 (layout in the module docstring)."""
        cfg = self.cfg
        lead = np.asarray(lead_pose_ego, np.float64)
        poly = self.trail_ego(odom_pose)
        if len(poly) == 0:
            poly = lead[None, :2]
        trail, length = resample_trail(poly, cfg.trail_spacing_m, cfg.n_trail)
        return np.concatenate([trail.ravel(), [min(length, (cfg.n_trail - 1) * cfg.trail_spacing_m)],
                               lead[:3], [lead_speed_mps, ego_speed_mps, ego_yaw_rate_radps]]).astype(np.float32)


# ----------------------------------------------------------------------------------------------
# the network
# ----------------------------------------------------------------------------------------------
class PlannerNet(nn.Module):
    """An MLP from the features (normalised by the training set's statistics) to the waypoints."""

    def __init__(self, cfg: PlannerConfig = PlannerConfig()):
        super().__init__()
        self.cfg = cfg
        f, k = cfg.n_features, 2 * cfg.n_waypoints
        self.register_buffer("x_mean", torch.zeros(f))
        self.register_buffer("x_std", torch.ones(f))
        self.register_buffer("y_mean", torch.zeros(k))
        self.register_buffer("y_std", torch.ones(k))
        layers, cin = [], f
        for _ in range(cfg.layers):
            layers += [nn.Linear(cin, cfg.hidden), nn.ReLU(inplace=True)]
            cin = cfg.hidden
        layers.append(nn.Linear(cin, k))
        self.mlp = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``x (B, n_features)`` raw features -> waypoints ``(B, n_waypoints, 2)`` in metres."""
        y = self.mlp((x - self.x_mean) / self.x_std) * self.y_std + self.y_mean
        return y.view(x.shape[0], self.cfg.n_waypoints, 2)

    @torch.no_grad()
    def plan(self, features: np.ndarray) -> np.ndarray:
        """One feature vector -> waypoints ``(n_waypoints, 2)`` float64."""
        x = torch.from_numpy(np.asarray(features, np.float32))[None]
        return self(x)[0].double().numpy()


def save_planner(net: PlannerNet, path, **extra) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save({"format": PLANNER_FORMAT, "config": asdict(net.cfg),
                "model": {k: v.detach().cpu().float() for k, v in net.state_dict().items()}, **extra}, tmp)
    tmp.replace(path)
    return path


def load_planner(path=None) -> tuple[PlannerNet, dict]:
    """The planner (eval mode) of a file written by :func:`train_planner` (default: the shipped one),
    and the raw dict (``metrics``, ``noise``, ...)."""
    path = Path(path) if path is not None else DEFAULT_PLANNER_PATH
    if not path.exists():
        raise FisheyeFollowError(f"{path}: planner not found (train one: fisheye-follow train-planner)")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:  # a truncated or foreign file
        raise FisheyeFollowError(f"{path}: not a readable planner ({exc.__class__.__name__}: {exc})") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != PLANNER_FORMAT:
        raise FisheyeFollowError(f"{path}: not a fisheye-follow planner file")
    net = PlannerNet(_config_from(ckpt["config"]))
    net.load_state_dict(ckpt["model"])
    return net.eval(), ckpt


# ----------------------------------------------------------------------------------------------
# simulated perception and the training set
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PerceptionNoise:
    """Errors added to the true lead pose and speed to stand in for a perception network's.

    Each error is a correlated part (first-order Gauss-Markov, time constant ``tau_s``: a network's
    errors persist over frames) plus white noise. Position errors are along the line of sight
    (range, the monocular weak direction) and across it, grown with range by
    ``clip(range / ref_range_m, 0.5, 2)``; a range scale bias (``range_bias_std``, a depth
    miscalibration) is drawn per sequence. All magnitudes are scaled by one factor drawn per
    sequence from ``scale``, so the planner sees better and worse perception. At scale 1 and 10 m
    the mean position error is about 0.9 m, the yaw error about 9 degrees and the speed error about
    0.7 m/s (the e2e network's open-loop test errors). ``dropout``: share of frames in which the lead
    counts as not seen (no trail update), besides the frames where it is truly out of view.
    """

    tau_s: float = 0.6
    range_ar_m: float = 0.7
    range_white_m: float = 0.4
    lateral_ar_m: float = 0.3
    lateral_white_m: float = 0.18
    range_bias_std: float = 0.025
    ref_range_m: float = 10.0
    yaw_ar_rad: float = 0.15
    yaw_white_rad: float = 0.12
    speed_ar_mps: float = 0.7
    speed_white_mps: float = 0.5
    scale: tuple[float, float] = (0.5, 1.5)
    dropout: float = 0.05

    @staticmethod
    def none() -> "PerceptionNoise":
        return PerceptionNoise(range_ar_m=0, range_white_m=0, lateral_ar_m=0, lateral_white_m=0, range_bias_std=0,
                               yaw_ar_rad=0, yaw_white_rad=0, speed_ar_mps=0, speed_white_mps=0, scale=(1.0, 1.0),
                               dropout=0.0)

    def sample(self, rng: np.random.Generator, lead_pose_ego: np.ndarray, lead_speed: np.ndarray, dt_s: float):
        """Noisy ``(pose (N, 3), speed (N,), dropped (N,) bool)`` for one sequence of true values."""
        n = len(lead_speed)
        a = math.exp(-dt_s / self.tau_s)
        b = math.sqrt(1.0 - a * a)

        def ar(sigma):
            e = rng.standard_normal(n)
            out = np.empty(n)
            x = e[0]
            for i in range(n):
                x = a * x + b * e[i] if i else x
                out[i] = x
            return sigma * out

        def err(sigma_ar, sigma_white):
            return ar(sigma_ar) + sigma_white * rng.standard_normal(n)

        k = rng.uniform(*self.scale)
        p = np.asarray(lead_pose_ego, np.float64)
        r = np.maximum(np.hypot(p[:, 0], p[:, 1]), 1e-3)
        grow = np.clip(r / self.ref_range_m, 0.5, 2.0)
        bx, by = p[:, 0] / r, p[:, 1] / r
        e_r = k * grow * err(self.range_ar_m, self.range_white_m) + r * k * self.range_bias_std * rng.standard_normal()
        e_l = k * grow * err(self.lateral_ar_m, self.lateral_white_m)
        noisy = p.copy()
        noisy[:, 0] += e_r * bx - e_l * by
        noisy[:, 1] += e_r * by + e_l * bx
        noisy[:, 2] += k * err(self.yaw_ar_rad, self.yaw_white_rad)
        speed = np.maximum(np.asarray(lead_speed, np.float64) + k * err(self.speed_ar_mps, self.speed_white_mps), 0.0)
        dropped = rng.random(n) < self.dropout
        return noisy, speed, dropped


_VECTORS = ("t_s", "odom_pose", "odom_speed_mps", "odom_yaw_rate_radps", "lead_pose_ego", "lead_speed_mps",
            "lead_visible_px", "waypoints_ego")


def _read_vectors(path) -> tuple[dict, dict]:
    """The attributes and the few vectors the planner needs of one episode (no image is read)."""
    import h5py

    from ..data.schema import FORMAT_NAME, SCHEMA_VERSION

    try:
        with h5py.File(path, "r") as f:
            attrs = {k: f.attrs[k] for k in ("format", "schema_version", "split", "dt_s", "episode_id")}
            if attrs["format"] != FORMAT_NAME or int(attrs["schema_version"]) != SCHEMA_VERSION:
                raise FisheyeFollowError(f"{path}: not a schema-{SCHEMA_VERSION} fisheye-follow episode")
            vec = {k: f["vectors"][k][()] for k in _VECTORS}
    except (OSError, KeyError) as exc:
        raise FisheyeFollowError(f"{path}: unreadable episode ({exc})") from None
    return attrs, vec


def build_planner_set(data_root, split: str, cfg: PlannerConfig = PlannerConfig(),
                      noise: PerceptionNoise = PerceptionNoise(), draws: int = 1, seed: int = 0):
    """Features ``X (M, F)`` float32, targets ``Y (M, K, 2)`` float32 (the expert plans) and the true
    lead positions ``(M, 2)`` (to measure the simulated errors) of every frame of ``split``, with
    ``draws`` independent perception-noise sequences per episode."""
    from ..data.episode_store import list_episodes

    paths = list_episodes(data_root)
    if not paths:
        raise FisheyeFollowError(f"{data_root}: no episodes")
    xs, ys, truth = [], [], []
    for path in paths:
        attrs, v = _read_vectors(path)
        if str(attrs["split"]) != split:
            continue
        eid = int(attrs["episode_id"])
        for d in range(draws):
            rng = np.random.default_rng([seed, eid, d])
            pose, speed, dropped = noise.sample(rng, v["lead_pose_ego"], v["lead_speed_mps"], float(attrs["dt_s"]))
            seen = (v["lead_visible_px"] > 0) & ~dropped
            trail = LeadTrail(cfg)
            for i in range(len(speed)):
                if seen[i]:
                    trail.add(float(v["t_s"][i]), v["odom_pose"][i], pose[i, :2])
                xs.append(trail.features(v["odom_pose"][i], pose[i], speed[i], float(v["odom_speed_mps"][i]),
                                         float(v["odom_yaw_rate_radps"][i])))
            ys.append(v["waypoints_ego"].astype(np.float32))
            truth.append(np.concatenate([v["lead_pose_ego"][:, :3], v["lead_speed_mps"][:, None]], 1))
    if not xs:
        raise FisheyeFollowError(f"{data_root}: no episode in split {split!r}")
    return np.stack(xs), np.concatenate(ys), np.concatenate(truth).astype(np.float32)


def _ade_fde(net: PlannerNet, x: np.ndarray, y: np.ndarray) -> dict:
    with torch.no_grad():
        pred = torch.cat([net(torch.from_numpy(x[i:i + 4096])) for i in range(0, len(x), 4096)]).numpy()
    d = np.linalg.norm(pred - y, axis=-1)
    return {"ade_m": float(d.mean()), "fde_m": float(d[:, -1].mean()), "samples": int(len(x))}


def _perception_error(cfg: PlannerConfig, x: np.ndarray, truth: np.ndarray) -> dict:
    k = 2 * cfg.n_trail
    return {"pose_xy_m": float(np.hypot(*(x[:, k + 1:k + 3] - truth[:, :2]).T).mean()),
            "pose_yaw_deg": float(np.degrees(np.abs(x[:, k + 3] - truth[:, 2])).mean()),
            "speed_mps": float(np.abs(x[:, k + 4] - truth[:, 3]).mean())}


def train_planner(data_root, out_path, steps: int = 3000, batch: int = 512, lr: float = 2e-3,
                  weight_decay: float = 1e-4, draws: int = 3, seed: int = 0, cfg: PlannerConfig = PlannerConfig(),
                  noise: PerceptionNoise = PerceptionNoise(), log_every: int = 500, progress: bool = True) -> dict:
    """Train the planner on the ``train`` split of ``data_root`` (features from the labels with
    simulated perception noise, ``draws`` noise sequences per episode, mirrored left-right at random),
    evaluate ADE/FDE on train and ``test``, and save it to ``out_path``. Returns the metrics."""
    t0 = time.perf_counter()
    torch.manual_seed(seed)
    x_tr, y_tr, truth_tr = build_planner_set(data_root, "train", cfg, noise, draws, seed)
    try:
        x_te, y_te, truth_te = build_planner_set(data_root, "test", cfg, noise, 1, seed + 1)
        x_cl, y_cl, _ = build_planner_set(data_root, "test", cfg, PerceptionNoise.none(), 1, seed + 1)
    except FisheyeFollowError:  # a dataset without a test split
        x_te = x_cl = None
    t_feat = time.perf_counter() - t0
    net = PlannerNet(cfg)
    mirror = cfg.mirror_columns
    xm = np.concatenate([x_tr, x_tr])
    xm[len(x_tr):, mirror] *= -1
    ym = np.concatenate([y_tr, y_tr]).reshape(2 * len(y_tr), -1)
    ym[len(y_tr):, 1::2] *= -1
    net.x_mean.copy_(torch.from_numpy(xm.mean(0)))
    net.x_std.copy_(torch.from_numpy(np.maximum(xm.std(0), 1e-3)))
    net.y_mean.copy_(torch.from_numpy(ym.mean(0)))
    net.y_std.copy_(torch.from_numpy(np.maximum(ym.std(0), 1e-3)))
    del xm, ym
    X, Y = torch.from_numpy(x_tr), torch.from_numpy(y_tr)
    cols = torch.tensor(mirror)
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=weight_decay)
    warm = max(1, min(100, steps // 10))

    def lr_factor(s):  # linear warm-up, then cosine decay to 5 %
        if s < warm:
            return (s + 1) / warm
        return 0.05 + 0.475 * (1 + math.cos(math.pi * (s - warm) / max(1, steps - warm)))

    sched = torch.optim.lr_scheduler.LambdaLR(opt, lr_factor)
    gen = torch.Generator().manual_seed(seed)
    losses = []
    net.train()
    for step in range(steps):
        idx = torch.randint(len(X), (min(batch, len(X)),), generator=gen)
        x, y = X[idx].clone(), Y[idx].clone()
        sign = torch.where(torch.rand(len(idx), generator=gen) < 0.5, -1.0, 1.0)
        x[:, cols] *= sign[:, None]
        y[..., 1] *= sign[:, None]
        loss = (net(x) - y).abs().mean()  # L1 per coordinate, like the e2e waypoint loss
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
        losses.append(loss.item())
        if progress and log_every and (step % log_every == 0 or step == steps - 1):
            print(f"planner step {step:5d}  loss {np.mean(losses[-log_every:]):.4f} m", flush=True)
    net.eval()
    n_eval = min(len(x_tr), 20000)
    metrics = {"train": _ade_fde(net, x_tr[:n_eval], y_tr[:n_eval]),
               "train_perception_error": _perception_error(cfg, x_tr, truth_tr),
               "loss_first": float(np.mean(losses[:min(20, len(losses))])),
               "loss_last": float(np.mean(losses[-min(100, len(losses)):])),
               "steps": steps, "feature_s": round(t_feat, 1)}
    if x_te is not None:
        metrics["test"] = _ade_fde(net, x_te, y_te)
        metrics["test_perception_error"] = _perception_error(cfg, x_te, truth_te)
        metrics["test_clean_inputs"] = _ade_fde(net, x_cl, y_cl)
    metrics["train_s"] = round(time.perf_counter() - t0, 1)
    save_planner(net, out_path, noise=asdict(noise), metrics=metrics,
                 training={"data": str(data_root), "steps": steps, "batch": batch, "lr": lr,
                           "weight_decay": weight_decay, "draws": draws, "seed": seed})
    return metrics
