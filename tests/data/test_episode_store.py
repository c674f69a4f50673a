"""Episode files: exact round trip, atomic writes, partial-file cleanup, split rule, manifest."""

import os
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from fisheye_follow.data import (IMAGE_FIELDS, SCHEMA_VERSION, VECTOR_FIELDS, BrokenEpisodeError, EpisodeReader,
                                 clean_partial, episode_exists, episode_path, list_episodes, read_episode_meta,
                                 read_manifest, split_for, write_episode, write_manifest)
from fisheye_follow.data.episode_store import decode_depth_m, encode_depth_cm, episode_id_of, link_episodes
from fisheye_follow.data.schema import synthetic_record

REPO = Path(__file__).resolve().parents[2]


def test_round_trip_is_exact_except_jpeg(tmp_path):
    rec = synthetic_record(episode_id=7, n=6, height=48, width=64, seed=1)
    path = write_episode(tmp_path, rec)
    assert path == tmp_path / "episodes" / "episode_000007.h5" and path.is_file()
    meta = read_episode_meta(path)
    assert meta["schema_version"] == SCHEMA_VERSION and meta["complete"] is True
    for key in ("episode_id", "scenario", "seed", "split", "tags", "conditions", "spec", "camera", "dt_s",
                "generator_version"):
        assert meta[key] == getattr(rec, key), key
    assert (meta["n_frames"], meta["height"], meta["width"]) == (6, 48, 64)
    with EpisodeReader(path) as r:
        assert len(r) == 6
        fr = r.frames(range(6))
        vec = r.vectors()
        one = r.frame(4)
    finite = np.isfinite(rec.depth_m)
    assert np.array_equal(np.isinf(fr["depth_m"]), np.isinf(rec.depth_m))
    assert np.array_equal(fr["depth_m"] == 0, rec.depth_m == 0)
    assert np.abs(fr["depth_m"][finite] - rec.depth_m[finite]).max() <= 0.005 + 1e-6
    assert fr["instance_id"].dtype == np.int32 and np.array_equal(fr["instance_id"], rec.instance_id)
    assert np.array_equal(fr["cls"], rec.cls)
    err = np.abs(fr["rgb"].astype(int) - rec.rgb.astype(int))
    assert fr["rgb"].shape == rec.rgb.shape and err.mean() < 6.0  # JPEG q92: lossy but close (noisy tiny image)
    box = fr["rgb"][rec.instance_id == 1].mean(0)  # RGB order kept: the lead box is red (200, 30, 30)
    assert box[0] > 150 and box[2] < 90
    for spec in VECTOR_FIELDS:
        assert vec[spec.name].dtype == np.dtype(spec.stored)
        assert np.array_equal(vec[spec.name], np.asarray(getattr(rec, spec.name)).astype(spec.stored)), spec.name
        assert np.array_equal(fr[spec.name], vec[spec.name])
    assert np.array_equal(one["depth_m"], fr["depth_m"][4]) and float(one["t_s"]) == rec.t_s[4]
    # non-contiguous selection
    sel = r.frames([5, 1, 3], images=("cls",))
    assert set(sel) >= {"cls", "t_s"} and "rgb" not in sel and np.array_equal(sel["cls"], rec.cls[[5, 1, 3]])


def test_depth_encoding_edges():
    d = np.array([0.0, 0.001, 0.004, 1.234, 655.34, 655.35, 800.0, np.inf], np.float32)
    cm = encode_depth_cm(d)
    assert cm.tolist() == [0, 1, 1, 123, 65534, 65535, 65535, 65535]
    back = decode_depth_m(cm)
    assert back[0] == 0 and np.isinf(back[-1]) and abs(back[3] - 1.23) < 1e-6


def test_write_refuses_invalid_records(tmp_path):
    rec = synthetic_record(n=4)
    rec.gap_m = rec.gap_m.copy()
    rec.gap_m[2] = np.nan
    with pytest.raises(ValueError, match="gap_m"):
        write_episode(tmp_path, rec)
    bad_t = synthetic_record(n=5).select_frames([0, 1, 3, 4])  # a dropped frame
    with pytest.raises(ValueError, match="missing frame"):
        write_episode(tmp_path, bad_t)
    short = synthetic_record(n=4)
    short.waypoints_ego = short.waypoints_ego[:, :5]
    with pytest.raises(ValueError, match="waypoints_ego"):
        write_episode(tmp_path, short)
    assert list_episodes(tmp_path) == [] and not list((tmp_path / "episodes").glob("*.tmp"))


def test_failed_write_leaves_nothing(tmp_path, monkeypatch):
    import fisheye_follow.data.episode_store as es

    calls = {"n": 0}
    real = es.encode_jpeg

    def failing(rgb, quality=92):
        calls["n"] += 1
        if calls["n"] == 3:
            raise RuntimeError("disk full")
        return real(rgb, quality)

    monkeypatch.setattr(es, "encode_jpeg", failing)
    with pytest.raises(RuntimeError, match="disk full"):
        write_episode(tmp_path, synthetic_record(episode_id=2, n=5))
    assert not episode_exists(tmp_path, 2) and list((tmp_path / "episodes").iterdir()) == []


def test_killed_write_leaves_only_tmp_which_clean_partial_removes(tmp_path):
    write_episode(tmp_path, synthetic_record(episode_id=1, n=3))
    # a writer killed (SIGKILL, no cleanup) in the middle of episode 5
    code = textwrap.dedent(f"""
        import os, signal
        import fisheye_follow.data.episode_store as es
        from fisheye_follow.data.schema import synthetic_record
        real, calls = es.encode_jpeg, [0]
        def dying(rgb, quality=92):
            calls[0] += 1
            if calls[0] == 3:
                os.kill(os.getpid(), signal.SIGKILL)
            return real(rgb, quality)
        es.encode_jpeg = dying
        es.write_episode({str(tmp_path)!r}, synthetic_record(episode_id=5, n=6))
    """)
    env = dict(os.environ, PYTHONPATH=str(REPO / "src"))
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, timeout=60)
    assert proc.returncode == -9, proc.stderr.decode()
    files = sorted(p.name for p in (tmp_path / "episodes").iterdir())
    assert files == ["episode_000001.h5", "episode_000005.h5.tmp"]
    assert not episode_exists(tmp_path, 5) and episode_exists(tmp_path, 1)
    assert list_episodes(tmp_path) == [episode_path(tmp_path, 1)]
    assert clean_partial(tmp_path, min_age_s=3600) == []  # too recent: a writer may still be busy
    assert clean_partial(tmp_path) == ["episode_000005.h5.tmp"]
    assert sorted(p.name for p in (tmp_path / "episodes").iterdir()) == ["episode_000001.h5"]


def test_reader_is_lazy_and_picklable(tmp_path):
    path = write_episode(tmp_path, synthetic_record(episode_id=3, n=4))
    r = EpisodeReader(path)
    assert r._h5 is None  # nothing opened until used
    assert len(r) == 4 and r._h5 is not None
    clone = pickle.loads(pickle.dumps(r))
    assert clone._h5 is None and np.array_equal(clone.frame(2)["cls"], r.frame(2)["cls"])
    r.close()
    clone.close()


def test_other_schema_version_is_refused(tmp_path):
    import h5py

    path = write_episode(tmp_path, synthetic_record(episode_id=4, n=3))
    with h5py.File(path, "r+") as f:
        f.attrs["schema_version"] = SCHEMA_VERSION + 1
    with pytest.raises(BrokenEpisodeError, match=r"schema version 2.*version 1 only") as exc:
        read_episode_meta(path)
    assert exc.value.path == str(path) and "episode_000004.h5" in str(exc.value)
    with pytest.raises(BrokenEpisodeError, match="schema_version"):
        len(EpisodeReader(path))


def test_split_is_deterministic_by_whole_episode():
    ids = range(3000)
    a = [split_for(i) for i in ids]
    assert a == [split_for(i) for i in ids]  # same in any order / process (no hash())
    frac = a.count("test") / len(a)
    assert 0.11 < frac < 0.16
    assert split_for(123, salt="other") in ("train", "test")
    assert [split_for(i, salt="x") for i in ids] != a  # the salt reshuffles
    assert all(split_for(i, test_fraction=0.0) == "train" for i in range(50))
    assert all(split_for(i, test_fraction=1.0) == "test" for i in range(50))
    # nesting: raising the fraction only moves episodes from train to test
    assert all(split_for(i, 0.3) == "test" for i in ids if split_for(i, 0.1333) == "test")


def test_manifest_counts_splits(tmp_path):
    for eid, split, n in [(0, "train", 4), (1, "test", 3), (2, "train", 5)]:
        write_episode(tmp_path, synthetic_record(episode_id=eid, n=n, split=split))
    (tmp_path / "episodes" / "episode_000009.h5.tmp").write_bytes(b"partial")
    path = write_manifest(tmp_path, {"n_episodes": 3, "image_size": [64, 48]})
    assert path == tmp_path / "dataset.json" and not (tmp_path / "dataset.json.tmp").exists()
    m = read_manifest(tmp_path)
    assert m["schema_version"] == SCHEMA_VERSION and m["generator_config"]["n_episodes"] == 3
    assert m["counts"] == {"episodes": {"train": 2, "test": 1}, "frames": {"train": 9, "test": 3}}
    assert [e["episode_id"] for e in m["episodes"]] == [0, 1, 2] and m["unreadable"] == []
    assert m["scenarios"]["synthetic"]["episodes"] == {"train": 2, "test": 1}


def test_link_episodes_includes_another_dataset_without_copying(tmp_path):
    old, new = tmp_path / "old", tmp_path / "new"
    for eid in (0, 1):
        write_episode(old, synthetic_record(episode_id=eid, n=3))
    write_episode(new, synthetic_record(episode_id=1000, n=2))
    assert link_episodes(old, new) == (2, 0)
    assert [episode_id_of(p) for p in list_episodes(new)] == [0, 1, 1000]
    assert all(episode_path(new, i).is_symlink() for i in (0, 1))
    assert read_episode_meta(episode_path(new, 1))["n_frames"] == 3
    assert link_episodes(old, new) == (0, 2)  # idempotent: a rerun of the same command
    other = tmp_path / "other"
    write_episode(other, synthetic_record(episode_id=1, n=4))
    with pytest.raises(FileExistsError, match="overlap"):
        link_episodes(other, new)
    with pytest.raises(FileNotFoundError):
        link_episodes(tmp_path / "missing", new)


def test_doc_describes_every_field():
    doc = (REPO / "docs" / "dataset.md").read_text()
    for spec in IMAGE_FIELDS + VECTOR_FIELDS:
        assert f"`{spec.name}`" in doc, spec.name
    assert f"SCHEMA_VERSION = {SCHEMA_VERSION}" in doc
