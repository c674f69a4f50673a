"""Dataset generation: the expert drives random scenarios; every recorded frame becomes a sample.

Episodes are independent and fully determined by ``(base seed, episode id)``: the scenario is
``random_scenario(episode_seed)`` and everything in it is seeded from that. So a dataset can be
generated in shards on many machines (``--shard I/N`` takes the ids ``i`` with ``i % N == I``) and
resumed after a kill: finished episodes are files under their final name (written atomically) and
are skipped; leftover temporary files are removed.

DART-style noise: the executed command is the expert's plus a perturbation (an Ornstein-Uhlenbeck
process on steering and acceleration with occasional stronger bursts), while the recorded label is
always the clean expert plan from the state actually reached — so the data shows recoveries. The
noise is switched off whenever the expert brakes for safety or the gap is short (``quiet_gap_m``).

Gap DART (``gap_offset_std_m`` > 0): the executed acceleration also carries ``-k_gap * offset``,
where ``offset`` is a slow OU process, so the perturbed car settles ``offset`` metres further from
(or closer to) the lead than the policy's gap before it drifts back. That puts the ego at the short
and long gaps a learned follower reaches in closed loop, each frame labelled with the clean plan
that recovers the policy's gap. It draws from its own random stream: a dataset without it is
unchanged. With a non-zero ``gap_offset_mean_m`` the process reverts to that mean instead of 0
(far-gap DART, a positive mean): it starts at 0 and settles within a few correlation times, so an
episode holds the drift back and then mostly a lead 10-20 m ahead, the range where a learned
follower loses it.

Late-start DART (``start_delay_max_s`` > 0): when the lead moves off while the ego stands, the
perturbed car keeps its brake on for a delay drawn from U(0, ``start_delay_max_s``) s before the
expert's command is executed again. A learned follower starts late (its plan lags the lead by
about 2 s), and there the lead drives away, often turning, to gaps and bearings the expert never
leaves it at; these frames show that view, labelled with the expert's catch-up plan. It draws
from its own random stream, and does nothing with a driving policy (DAgger starts late on its own).

DAgger (``policy_checkpoint`` set): the trained network drives instead of the perturbed expert, the
expert labels every frame and takes over near trouble (:mod:`.dagger`); no noise is added. The
episodes are tagged ``dagger`` and rendered at every control step (the network's rate in closed loop).
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import time
from dataclasses import asdict, dataclass

import numpy as np

from .. import __version__
from ..agents.expert import ExpertAgent
from ..camera.calib_file import format_calib_results
from ..camera.default import DEFAULT_IMAGE_SIZE
from ..errors import FisheyeFollowError
from ..protocol import ACTUATOR_LIMITS, DT_S, STANDING_MPS
from ..sim.odometry import relative_pose
from ..sim.renderer import LEAD_INSTANCE_ID
from ..sim.scenario import build_world, random_scenario
from ..sim.simulation import SimConfig, Simulation
from ..sim.vehicle_dynamics import Command
from .dagger import PolicyDriver, TakeoverConfig
from .episode_store import clean_partial, episode_exists, list_episodes, split_for, write_episode, write_manifest
from .schema import EpisodeRecord


@dataclass(frozen=True)
class GenerateConfig:
    frames: int = 30_000  # frames in the whole dataset (all shards)
    frames_per_episode: int = 150  # recorded frames per episode (fewer if the scenario ends)
    record_every: int = 2  # record one of every k control steps (20 Hz / 2 = 10 Hz)
    warmup_s: float = 1.0  # driven before the first recorded frame
    image_size: tuple[int, int] = DEFAULT_IMAGE_SIZE
    seed: int = 0
    steer_noise_rad: float = 0.03  # OU std of the steering perturbation
    accel_noise_mps2: float = 0.35  # OU std of the acceleration perturbation
    noise_tau_s: float = 1.0  # OU correlation time
    burst_probability: float = 0.01  # per step: start a 1 s burst of three times the noise
    test_fraction: float = 0.1333  # 4,000 of 30,000 in the paper
    first_episode: int = 0  # episode ids first_episode, first_episode + 1, ... (to add to a dataset)
    gap_offset_std_m: float = 0.0  # gap DART: OU std of the gap offset the perturbed car holds (0: off)
    gap_offset_tau_s: float = 3.0  # its correlation time
    gap_offset_mean_m: float = 0.0  # far-gap DART: the mean the offset reverts to (0: a zero-mean offset)
    quiet_gap_m: float = 3.0  # no perturbation below this gap
    policy_checkpoint: str = ""  # DAgger: this network drives (no supervisor), the expert labels (empty: off)
    policy_onnx_dir: str = ""  # run it on onnxruntime from this export (empty: PyTorch)
    takeover: TakeoverConfig = TakeoverConfig()  # DAgger: when the expert takes the wheel
    stop_window_s: float = 0.0  # > 0: record from this long before the lead's first stop (0: from the start)
    require_tag: str = ""  # only scenarios with this tag (e.g. junction_stop): other draws are skipped
    start_delay_max_s: float = 0.0  # late-start DART: stand up to this long after the lead moves off (0: off)

    @property
    def episodes(self) -> int:
        return int(math.ceil(self.frames / self.frames_per_episode))


def episode_seed(base_seed: int, episode_id: int) -> int:
    return (int(base_seed) * 1_000_003 + int(episode_id) * 7_919 + 12_345) % (2**31 - 1)


def camera_dict(rig) -> dict:
    m = rig.mount
    return {"calib_results_txt": format_calib_results(rig.camera),
            "max_incidence_deg": math.degrees(rig.camera.max_incidence_rad),
            "mount": {"x_m": m.x_m, "y_m": m.y_m, "z_m": m.z_m, "roll_deg": math.degrees(m.roll_rad),
                      "pitch_deg": math.degrees(m.pitch_rad), "yaw_deg": math.degrees(m.yaw_rad)},
            "image_size": [rig.camera.width, rig.camera.height]}


class _Perturbation:
    """OU noise on (accel, steer) with bursts; seeded."""

    def __init__(self, cfg: GenerateConfig, rng: np.random.Generator):
        self.cfg, self.rng = cfg, rng
        self.state = np.zeros(2)
        self.burst_left = 0

    def sample(self) -> np.ndarray:
        c = self.cfg
        if self.burst_left == 0 and self.rng.random() < c.burst_probability:
            self.burst_left = int(1.0 / DT_S)
        scale = 3.0 if self.burst_left > 0 else 1.0
        self.burst_left = max(0, self.burst_left - 1)
        a = math.exp(-DT_S / c.noise_tau_s)
        sigma = np.array([c.accel_noise_mps2, c.steer_noise_rad]) * scale
        self.state = a * self.state + math.sqrt(1 - a * a) * sigma * self.rng.standard_normal(2)
        return self.state


LEAD_MOVING_MPS = 0.5  # late-start DART: above this a lead at rest has moved off
LATE_START_BRAKE_MPS2 = -1.0  # the brake the standing car holds meanwhile


class _LateStart:
    """Late-start DART: whether the perturbed car still holds its brake after the lead moved off.

    Armed while the ego stands (below ``STANDING_MPS``) behind a lead at rest; when the lead moves
    off (above ``LEAD_MOVING_MPS``), a delay U(0, ``max_s``) is drawn and the brake holds that long.
    Re-armed once the ego drives again."""

    def __init__(self, max_s: float, rng: np.random.Generator):
        self.max_s, self.rng = max_s, rng
        self.armed, self.hold_until_s = False, -1.0

    def holding(self, t_s: float, ego_v_mps: float, lead_v_mps: float) -> bool:
        if self.max_s <= 0:
            return False
        if ego_v_mps < STANDING_MPS and lead_v_mps < STANDING_MPS:
            self.armed = True
        elif self.armed and ego_v_mps < STANDING_MPS and lead_v_mps > LEAD_MOVING_MPS:
            self.armed = False
            self.hold_until_s = t_s + float(self.rng.uniform(0.0, self.max_s))
        return t_s < self.hold_until_s


MAX_ATTEMPTS = 4
MAX_TAG_DRAWS = 64  # with require_tag: draws looked at per episode for one that has the tag
DRAW_SEED_STEP = 104_729  # a redraw's scenario seed is the episode's plus this times the draw


def generate_episode(cfg: GenerateConfig, episode_id: int) -> EpisodeRecord:
    """Drive one random scenario with the (perturbed) expert and record it.

    A drawn scenario that cannot be built, or that the expert does not drive without collision, is
    replaced by the next draw (``attempt`` 1, 2, ...), deterministically; after ``MAX_ATTEMPTS``
    the episode fails with the reasons. With ``require_tag``, draws without the tag are skipped
    (not counted as attempts).
    """
    errors = []
    seeds = (episode_seed(cfg.seed, episode_id) + draw * DRAW_SEED_STEP for draw in range(MAX_TAG_DRAWS))
    if cfg.require_tag:
        seeds = (seed for seed in seeds if _has_tag(seed, cfg.require_tag))
    for attempt, seed in zip(range(MAX_ATTEMPTS), seeds):
        try:
            return _drive_and_record(cfg, episode_id, seed)
        except (FisheyeFollowError, EpisodeFailed) as exc:
            errors.append(f"attempt {attempt} (seed {seed}): {exc}")
    if not errors:
        raise EpisodeFailed(f"episode {episode_id}: none of {MAX_TAG_DRAWS} draws has the tag {cfg.require_tag!r}")
    raise EpisodeFailed(f"episode {episode_id}: no usable scenario in {len(errors)} draws: " + "; ".join(errors))


def _has_tag(seed: int, tag: str) -> bool:
    try:
        return tag in random_scenario(seed).tags
    except FisheyeFollowError:
        return False


class EpisodeFailed(RuntimeError):
    """An episode that could not be generated (see the message for each attempt)."""


_POLICY_AGENTS: dict = {}  # (checkpoint, onnx dir) -> agent, loaded once per worker process


def policy_driver(cfg: GenerateConfig) -> PolicyDriver | None:
    """The DAgger driver of ``cfg`` (None without ``policy_checkpoint``); its network is loaded once."""
    if not cfg.policy_checkpoint:
        return None
    key = (cfg.policy_checkpoint, cfg.policy_onnx_dir)
    if key not in _POLICY_AGENTS:
        from ..agents.e2e import load_e2e_agent

        backend = "onnxruntime" if cfg.policy_onnx_dir else "torch"
        _POLICY_AGENTS[key] = load_e2e_agent(cfg.policy_checkpoint, name="dagger", supervisor=False,
                                             backend=backend, onnx_dir=cfg.policy_onnx_dir or None)
    return PolicyDriver(_POLICY_AGENTS[key], cfg.takeover)


def _drive_and_record(cfg: GenerateConfig, episode_id: int, seed: int) -> EpisodeRecord:
    spec = random_scenario(seed)
    world = build_world(spec, seed)
    driver = policy_driver(cfg)
    render_every = 1 if driver is not None else cfg.record_every
    sim = Simulation(world, config=SimConfig(image_size=tuple(cfg.image_size), render_every=render_every))
    expert = ExpertAgent()
    noise = _Perturbation(cfg, np.random.default_rng(seed + 99))
    gap_rng = np.random.default_rng(seed + 7)
    gap_offset, k_gap = 0.0, expert.cfg.gains.k_gap
    a_gap = math.exp(-DT_S / cfg.gap_offset_tau_s)
    late = _LateStart(cfg.start_delay_max_s, np.random.default_rng(seed + 13))
    obs = sim.reset()
    start = window_start_step(cfg, world)
    warmup = start + int(round(cfg.warmup_s / DT_S))
    if driver is not None and start > 0:
        driver.reset(expert_first_s=start * DT_S)  # the network gets the wheel once things are settled
    rows: dict[str, list] = {k: [] for k in (
        "rgb", "depth_m", "instance_id", "cls", "t_s", "ego_pose_world", "ego_speed_mps", "ego_accel_mps2",
        "ego_steer_rad", "odom_pose", "odom_speed_mps", "odom_yaw_rate_radps", "lead_pose_world", "lead_pose_ego",
        "lead_speed_mps", "lead_accel_mps2", "waypoints_ego", "command_expert", "command_executed", "gap_m",
        "e_long_m", "e_lat_m", "camera_jitter_rad", "lead_visible_px")}
    info = sim.last_info
    while len(rows["t_s"]) < cfg.frames_per_episode and not sim.done:
        cmd = expert.step(obs)
        if driver is not None and sim.steps >= start:
            executed = driver.command(obs, info, cmd)
        else:
            quiet = expert.last_safety_brake or info.gap_m < cfg.quiet_gap_m or sim.steps < warmup
            delta = np.zeros(2) if quiet else noise.sample()
            if cfg.gap_offset_std_m > 0 or cfg.gap_offset_mean_m != 0:
                gap_offset = (cfg.gap_offset_mean_m + a_gap * (gap_offset - cfg.gap_offset_mean_m)
                              + math.sqrt(1 - a_gap * a_gap) * cfg.gap_offset_std_m * gap_rng.standard_normal())
                if not quiet:
                    delta = delta + np.array([-k_gap * gap_offset, 0.0])
            executed = Command(
                accel_mps2=float(np.clip(cmd.accel_mps2 + delta[0], ACTUATOR_LIMITS.accel_min_mps2,
                                         ACTUATOR_LIMITS.accel_max_mps2)),
                steer_rad=float(np.clip(cmd.steer_rad + delta[1], -ACTUATOR_LIMITS.steer_max_rad,
                                        ACTUATOR_LIMITS.steer_max_rad)))
            if late.holding(sim.t, info.ego.v_mps, info.lead.v_mps) and not expert.last_safety_brake:
                executed = Command(accel_mps2=min(LATE_START_BRAKE_MPS2, cmd.accel_mps2), steer_rad=cmd.steer_rad)
        if sim.steps >= warmup and sim.steps % cfg.record_every == 0:
            _record(rows, sim, info, expert, obs, cmd, executed)
        sim.rendering = sim.steps + 1 >= start  # the first step of the window sees a frame
        obs, info, _ = sim.step(executed)
    if sim.collision is not None and driver is not None:
        _drop_last(rows, int(round(1.0 / (cfg.record_every * DT_S))))  # the crash itself teaches nothing
    elif sim.collision is not None:
        raise EpisodeFailed(f"{spec.name}: the expert collided with {sim.collision} at t={sim.t:.2f} s")
    if len(rows["t_s"]) < 2:
        raise EpisodeFailed(f"{spec.name}: the scenario ended before two frames were recorded")
    arrays = {k: np.asarray(v) for k, v in rows.items()}
    return EpisodeRecord(
        episode_id=int(episode_id), scenario=spec.name, seed=seed, split=split_for(episode_id, cfg.test_fraction),
        tags=list(getattr(spec, "tags", [])) + (["dagger"] if driver is not None else [])
        + (["stop_window"] if start > 0 else []), conditions=_jsonable(getattr(world, "conditions", {})),
        spec=spec.to_dict(), camera=camera_dict(sim.rig), dt_s=cfg.record_every * DT_S,
        generator_version=__version__, **arrays)


def window_start_step(cfg: GenerateConfig, world) -> int:
    """The control step the recorded window starts at: 0, or with ``stop_window_s`` the step that
    long before the lead first comes to rest (0 when it never does within the scenario, or does
    within the window).
    Before it the expert drives with nothing rendered or recorded, so the frames of an episode
    hold the approach and the stop itself rather than the first seconds of every scenario."""
    if cfg.stop_window_s <= 0:
        return 0
    t_stop = first_stop_in_scenario_s(world.lead_speed, world.duration_s)
    if t_stop is None:
        return 0
    return max(0, int(round((t_stop - cfg.stop_window_s) / DT_S)))


def first_stop_in_scenario_s(lead_speed, duration_s: float) -> float | None:
    """When the lead (its :class:`SpeedProfile`) first comes to rest, if that is at least 1 s before
    the scenario ends; else None."""
    t_stop = lead_speed.first_stop_s()
    return t_stop if t_stop is not None and t_stop <= duration_s - 1.0 else None


def _drop_last(rows: dict, n: int) -> None:
    for v in rows.values():
        del v[max(0, len(v) - n):]


def _jsonable(obj):
    if hasattr(obj, "__dataclass_fields__"):
        return asdict(obj)
    return dict(obj) if isinstance(obj, dict) else {"value": str(obj)}


def _record(rows, sim, info, expert, obs, cmd, executed) -> None:
    f = info.frame
    ego, lead = sim.ego, sim.lead
    rows["rgb"].append(f.rgb)
    rows["depth_m"].append(f.depth_m)
    rows["instance_id"].append(f.instance_id)
    rows["cls"].append(f.cls)
    rows["t_s"].append(sim.t)
    rows["ego_pose_world"].append(ego.pose)
    rows["ego_speed_mps"].append(ego.v_mps)
    rows["ego_accel_mps2"].append(ego.accel_mps2)
    rows["ego_steer_rad"].append(ego.steer_rad)
    rows["odom_pose"].append(obs.odometry.pose_odom)
    rows["odom_speed_mps"].append(obs.odometry.speed_mps)
    rows["odom_yaw_rate_radps"].append(obs.odometry.yaw_rate_radps)
    rows["lead_pose_world"].append(lead.pose)
    rows["lead_pose_ego"].append(relative_pose(ego.pose, lead.pose))
    rows["lead_speed_mps"].append(lead.v_mps)
    rows["lead_accel_mps2"].append(lead.accel_mps2)
    rows["waypoints_ego"].append(expert.plan(obs.privileged))
    rows["command_expert"].append((cmd.accel_mps2, cmd.steer_rad))
    rows["command_executed"].append((executed.accel_mps2, executed.steer_rad))
    rows["gap_m"].append(info.gap_m)
    rows["e_long_m"].append(info.e_long_m)
    rows["e_lat_m"].append(info.e_lat_m)
    rows["camera_jitter_rad"].append(info.jitter_rad)
    rows["lead_visible_px"].append(int((f.instance_id == LEAD_INSTANCE_ID).sum()))


# ---------------------------------------------------------------------------------------------
# the job: many episodes, workers, shards, resume
# ---------------------------------------------------------------------------------------------
def _worker(args) -> tuple[int, int, float, str | None]:
    cfg, root, episode_id = args
    t0 = time.perf_counter()
    try:
        record = generate_episode(cfg, episode_id)
    except EpisodeFailed as exc:
        return episode_id, 0, time.perf_counter() - t0, str(exc)
    write_episode(root, record)
    return episode_id, len(record.t_s), time.perf_counter() - t0, None


def _init_worker() -> None:
    import torch

    torch.set_num_threads(1)  # the workers are the parallelism


def shard_ids(cfg: GenerateConfig, shard: tuple[int, int]) -> list[int]:
    index, count = shard
    if not 0 <= index < count:
        raise ValueError(f"shard {index}/{count}: need 0 <= I < N")
    return [i for i in range(cfg.first_episode, cfg.first_episode + cfg.episodes) if i % count == index]


def generate_dataset(root, cfg: GenerateConfig, workers: int = 2, shard: tuple[int, int] = (0, 1),
                     progress: bool = True) -> dict:
    """Generate (or finish) the episodes of this shard under ``root``; returns a summary."""
    from tqdm import tqdm

    os.makedirs(root, exist_ok=True)
    removed = clean_partial(root)
    ids = shard_ids(cfg, shard)
    todo = [i for i in ids if not episode_exists(root, i)]
    done_before = len(ids) - len(todo)
    bar = tqdm(total=len(ids) * cfg.frames_per_episode, initial=done_before * cfg.frames_per_episode,
               unit="frame", disable=not progress, desc=f"generate shard {shard[0]}/{shard[1]}")
    t0 = time.perf_counter()
    frames = 0
    failed = []
    jobs = [(cfg, str(root), i) for i in todo]
    if workers <= 1:
        results = map(_worker, jobs)
        pool = None
    else:
        pool = mp.get_context("spawn").Pool(workers, initializer=_init_worker)
        results = pool.imap_unordered(_worker, jobs)
    try:
        for eid, n, _dt, error in results:
            frames += n
            if error is not None:
                failed.append(error)
                bar.write(f"episode {eid} failed: {error}")
            bar.update(cfg.frames_per_episode)
    finally:
        bar.close()
        if pool is not None:
            pool.terminate()
            pool.join()
    wall = time.perf_counter() - t0
    write_manifest(root, {"generator": asdict(cfg), "version": __version__})
    return {"episodes_done_before": done_before, "episodes_generated": len(todo), "frames_generated": frames,
            "wall_s": wall, "frames_per_s": frames / wall if wall > 0 else float("nan"),
            "partial_files_removed": removed, "episodes_total": len(list_episodes(root)), "failed": failed}
