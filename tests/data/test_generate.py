"""Dataset generation: deterministic by seed, resumable after a kill, labels consistent, sharded."""

import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from fisheye_follow.data.check import check_dataset
from fisheye_follow.data.episode_store import EpisodeReader, list_episodes
from fisheye_follow.data.generate import GenerateConfig, generate_dataset, generate_episode, shard_ids

SMALL = dict(frames_per_episode=12, image_size=(128, 96), seed=5)


def test_same_seed_same_episode_bit_for_bit():
    cfg = GenerateConfig(frames=24, **SMALL)
    a, b = generate_episode(cfg, 1), generate_episode(cfg, 1)
    assert a.scenario == b.scenario and a.seed == b.seed
    for name in ("rgb", "depth_m", "instance_id", "waypoints_ego", "ego_pose_world", "command_executed"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    c = generate_episode(cfg, 2)
    assert c.seed != a.seed


def test_labels_are_consistent_with_the_recorded_future():
    cfg = GenerateConfig(frames=60, frames_per_episode=60, image_size=(128, 96), seed=1, steer_noise_rad=0.0,
                         accel_noise_mps2=0.0, burst_probability=0.0)
    rec = generate_episode(cfg, 0)
    dt = rec.dt_s
    errs = []
    for k in range(len(rec.t_s)):
        x, y, yaw = rec.ego_pose_world[k]
        c, s = np.cos(yaw), np.sin(yaw)
        for j, wp in enumerate(rec.waypoints_ego[k]):
            future = k + int(round(0.3 * (j + 1) / dt))
            if future >= len(rec.t_s):
                break
            planned = np.array([x + c * wp[0] - s * wp[1], y + s * wp[0] + c * wp[1]])
            errs.append(np.linalg.norm(planned - rec.ego_pose_world[future, :2]))
    assert len(errs) > 100
    assert np.median(errs) < 0.35 and np.percentile(errs, 90) < 1.0, (np.median(errs), np.percentile(errs, 90))
    # the lead is seen in most frames, and the mask count matches the ids
    assert (rec.lead_visible_px > 0).mean() > 0.8
    assert (rec.lead_visible_px == (rec.instance_id == 1).sum(axis=(1, 2))).all()


def test_resume_after_kill_does_not_redo_or_corrupt(tmp_path):
    root = tmp_path / "ds"
    code = (f"from fisheye_follow.data.generate import GenerateConfig, generate_dataset\n"
            f"generate_dataset({str(root)!r}, GenerateConfig(frames=48, **{SMALL!r}), workers=1, progress=False)\n")
    proc = subprocess.Popen([sys.executable, "-c", code])
    deadline = time.time() + 120
    while time.time() < deadline and len(list_episodes(root)) < 1:
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = {p.name: p.stat().st_mtime_ns for p in list_episodes(root)}
    assert 1 <= len(done) < 4
    summary = generate_dataset(root, GenerateConfig(frames=48, **SMALL), workers=1, progress=False)
    assert summary["episodes_done_before"] == len(done)
    assert summary["episodes_generated"] == 4 - len(done)
    after = {p.name: p.stat().st_mtime_ns for p in list_episodes(root)}
    assert all(after[n] == t for n, t in done.items())  # finished episodes untouched
    assert not list((root / "episodes").glob("*.tmp"))
    report = check_dataset(root)
    assert report.ok, report.format()
    with EpisodeReader(list_episodes(root)[0]) as r:
        assert len(r) == 12


def test_shards_partition_the_episodes():
    cfg = GenerateConfig(frames=100, frames_per_episode=10)
    parts = [shard_ids(cfg, (i, 3)) for i in range(3)]
    assert sorted(sum(parts, [])) == list(range(10)) and not set(parts[0]) & set(parts[1])




def test_added_episodes_start_at_first_episode():
    cfg = GenerateConfig(frames=30, frames_per_episode=10, first_episode=200)
    assert sorted(sum((shard_ids(cfg, (i, 2)) for i in range(2)), [])) == [200, 201, 202]


def test_generate_include_links_a_base_dataset_then_adds_episodes(tmp_path, capsys):
    from fisheye_follow.cli import main

    base, new = tmp_path / "base", tmp_path / "new"
    generate_dataset(base, GenerateConfig(frames=12, **SMALL), workers=1, progress=False)
    args = ["generate", "--out", str(new), "--include", str(base), "--frames", "12", "--frames-per-episode", "12",
            "--size", "128", "96", "--seed", "5", "--first-episode", "100", "--workers", "1"]
    assert main(args) == 0
    assert "1 episodes linked" in capsys.readouterr().out
    assert [p.name for p in list_episodes(new)] == ["episode_000000.h5", "episode_000100.h5"]
    assert list_episodes(new)[0].resolve() == list_episodes(base)[0].resolve()
    assert check_dataset(new).ok
    assert main(args[:-4] + ["--first-episode", "0", "--workers", "1"]) == 0  # rerun: nothing new
    assert main(["generate", "--out", str(new), "--include", str(tmp_path / "nothing"), "--frames", "0"]) == 2
    assert "--include" in capsys.readouterr().err


def test_gap_dart_moves_the_gap_and_leaves_the_clean_labels():
    base = dict(frames=150, frames_per_episode=150, image_size=(128, 96), seed=5, quiet_gap_m=2.0)
    plain = generate_episode(GenerateConfig(**base), 201)
    dart = generate_episode(GenerateConfig(**base, gap_offset_std_m=4.0), 201)
    assert plain.scenario == dart.scenario
    # the same scenario and accel/steer noise, but the perturbed car holds other gaps
    assert np.std(dart.e_long_m) > 1.5 * np.std(plain.e_long_m)
    # executed = expert + perturbation; the label is always the expert's own plan and command
    assert not np.allclose(dart.command_executed[:, 0], dart.command_expert[:, 0], atol=0.05)
    assert np.all(dart.gap_m > 0.5)


def test_far_gap_dart_holds_the_lead_far_and_labels_the_catch_up():
    base = dict(frames=150, frames_per_episode=150, image_size=(128, 96), seed=5, quiet_gap_m=2.0,
                gap_offset_std_m=4.0)
    zero_mean = generate_episode(GenerateConfig(**base), 201)
    far = generate_episode(GenerateConfig(**base, gap_offset_mean_m=9.0), 201)
    assert far.scenario == zero_mean.scenario
    # the offset starts at 0 and settles around +9 m: the lead ends up well beyond 12 m
    assert np.mean(zero_mean.gap_m > 12.0) == 0.0 and np.mean(far.gap_m > 12.0) > 0.3
    assert np.median(far.gap_m[-50:]) > np.median(zero_mean.gap_m[-50:]) + 5.0
    # the label is the clean expert's: where the lead is far ahead it plans to close up (its last
    # waypoint is further than the constant-speed one), while the car executes the held-back command
    far_frames = far.gap_m > 12.0
    v = far.ego_speed_mps[far_frames]
    assert np.mean(far.waypoints_ego[far_frames, -1, 0] > v * 3.0) > 0.8
    assert np.mean(far.command_executed[far_frames, 0] < far.command_expert[far_frames, 0]) > 0.8


def test_stop_window_records_the_approach_and_the_stop():
    from fisheye_follow.sim.scenario import build_world, random_scenario
    from fisheye_follow.data.generate import episode_seed, window_start_step

    cfg = GenerateConfig(frames=40, frames_per_episode=40, image_size=(128, 96), seed=5, stop_window_s=3.0)
    eid = next(i for i in range(50)  # the first episode whose lead stops well into the scenario
               if (random_scenario(episode_seed(5, i)).tags[1] in ("stop_and_go", "emergency_stop")
                   and window_start_step(cfg, build_world(random_scenario(episode_seed(5, i)),
                                                          episode_seed(5, i))) > 100))
    world = build_world(random_scenario(episode_seed(5, eid)), episode_seed(5, eid))
    t_stop = world.lead_speed.first_stop_s()
    rec = generate_episode(cfg, eid)
    assert "stop_window" in rec.tags and len(rec.t_s) == 40
    assert rec.t_s[0] == pytest.approx(t_stop - 3.0 + cfg.warmup_s, abs=0.11)  # after the window's warm-up
    assert rec.lead_speed_mps[0] > 0.5 and rec.lead_speed_mps.min() < 0.05  # it comes to rest in the window
    assert np.array_equal(rec.rgb, generate_episode(cfg, eid).rgb)  # deterministic
    plain = generate_episode(GenerateConfig(frames=40, frames_per_episode=40, image_size=(128, 96), seed=5), eid)
    assert plain.t_s[0] == pytest.approx(cfg.warmup_s) and "stop_window" not in plain.tags


def test_require_tag_skips_draws_without_it():
    from fisheye_follow.data.generate import EpisodeFailed, episode_seed
    from fisheye_follow.sim.scenario import random_scenario

    cfg = GenerateConfig(frames=10, frames_per_episode=10, image_size=(128, 96), seed=5, require_tag="junction_stop")
    eid = next(i for i in range(50) if "junction_stop" not in random_scenario(episode_seed(5, i)).tags)
    rec = generate_episode(cfg, eid)  # its first draw has no junction stop: a later one is driven
    assert "junction_stop" in rec.tags and len(rec.t_s) == 10
    with pytest.raises(EpisodeFailed, match="has the tag 'no_such_tag'"):
        generate_episode(GenerateConfig(frames=10, frames_per_episode=10, image_size=(128, 96), seed=5,
                                        require_tag="no_such_tag"), eid)


def test_late_start_holds_only_after_the_lead_moves_off_from_a_shared_standstill():
    from fisheye_follow.data.generate import _LateStart

    late = _LateStart(3.0, np.random.default_rng(0))
    assert not late.holding(0.0, ego_v_mps=5.0, lead_v_mps=5.0)  # driving: nothing to delay
    assert not late.holding(1.0, ego_v_mps=0.0, lead_v_mps=0.0)  # both stand: armed, not holding yet
    assert late.holding(2.0, ego_v_mps=0.0, lead_v_mps=1.0)  # the lead moves off: the hold starts
    delay = late.hold_until_s - 2.0
    assert 0.0 < delay < 3.0
    assert not late.holding(2.0 + delay + 0.01, ego_v_mps=0.0, lead_v_mps=2.0)  # over: the expert drives
    late.holding(5.0, ego_v_mps=2.0, lead_v_mps=3.0)
    assert not late.holding(6.0, ego_v_mps=0.1, lead_v_mps=3.0)  # not re-armed without a shared standstill
    assert not _LateStart(0.0, np.random.default_rng(0)).holding(1.0, 0.0, 1.0)  # off


def test_late_start_dart_lets_the_lead_drive_off_and_keeps_the_clean_labels():
    base = dict(frames=110, frames_per_episode=110, image_size=(128, 96), seed=5, stop_window_s=3.0,
                require_tag="junction_stop")
    eid = 3
    plain = generate_episode(GenerateConfig(**base), eid)
    late = generate_episode(GenerateConfig(**base, start_delay_max_s=4.0), eid)
    assert plain.scenario == late.scenario

    def standing_while_lead_moves(rec):
        return (rec.ego_speed_mps < 0.3) & (rec.lead_speed_mps > 0.5)

    assert standing_while_lead_moves(plain).sum() <= 5  # the expert moves off within half a second
    braked = standing_while_lead_moves(late) & (late.command_executed[:, 0] < 0)
    assert braked.sum() >= 10  # the perturbed car stood at least 1 s longer, brake on,
    assert np.all(late.command_expert[braked, 0] > 0)  # while the label is the expert's command to go
    assert late.gap_m.max() > plain.gap_m.max() + 3.0  # so the lead got further away
