"""check_dataset finds each kind of broken episode, and the loader refuses it naming the file."""

import h5py
import numpy as np
import pytest

from fisheye_follow.data import BrokenEpisodeError, check_dataset, episode_path, write_episode, write_manifest
from fisheye_follow.data.clips import ClipDataset
from fisheye_follow.data.schema import synthetic_record

GOOD, BAD = 10, 11


def _flip(path, offset, n=4):
    with open(path, "r+b") as fh:
        fh.seek(offset)
        data = bytearray(fh.read(n))
        fh.seek(offset)
        fh.write(bytes(b ^ 0xFF for b in data))


def truncate(path):
    size = path.stat().st_size
    with open(path, "r+b") as fh:
        fh.truncate(int(size * 0.6))


def flip_depth_chunk(path):
    with h5py.File(path, "r") as f:
        info = f["images/depth_cm"].id.get_chunk_info(2)  # frame 2's chunk
    _flip(path, info.byte_offset + info.size // 2)


def flip_jpeg_bytes(path):
    with h5py.File(path, "r") as f:
        jpeg = bytes(f["images/rgb_jpeg"][3])
    raw = path.read_bytes()
    at = raw.index(jpeg)  # the vlen heap holds the bytes as they are
    _flip(path, at + len(jpeg) // 2, n=2)


def delete_dataset(path):
    with h5py.File(path, "r+") as f:
        del f["vectors/gap_m"]


def nan_in_vector(path):
    with h5py.File(path, "r+") as f:
        f["vectors/waypoints_ego"][3, 4, 0] = np.nan


def other_schema(path):
    with h5py.File(path, "r+") as f:
        f.attrs["schema_version"] = 99


def not_complete(path):
    with h5py.File(path, "r+") as f:
        f.attrs["complete"] = False


def wrong_shape(path):
    with h5py.File(path, "r+") as f:
        del f["vectors/lead_pose_ego"]
        f["vectors"].create_dataset("lead_pose_ego", data=np.zeros((6, 2), np.float32))


CASES = {  # corruption -> (code the report must give, text in that reason, refused at construction)
    "truncated": (truncate, "unreadable", "truncated", True),
    "flipped_chunk": (flip_depth_chunk, "checksum", "images/depth_cm", False),
    "flipped_jpeg": (flip_jpeg_bytes, "crc32", "frame(s) 3", False),
    "missing_dataset": (delete_dataset, "missing", "vectors/gap_m", True),
    "nan_vector": (nan_in_vector, "non_finite", "vectors/waypoints_ego has NaN/inf at frame(s) [3]", True),
    "schema_version": (other_schema, "schema_version", "schema version 99", True),
    "incomplete": (not_complete, "incomplete", "complete", True),
    "wrong_shape": (wrong_shape, "shape", "vectors/lead_pose_ego", True),
}


def _dataset(root):
    write_episode(root, synthetic_record(episode_id=GOOD, n=6, seed=1))
    write_episode(root, synthetic_record(episode_id=BAD, n=6, seed=2))
    return episode_path(root, BAD)


def test_a_sound_dataset_passes(tmp_path):
    _dataset(tmp_path)
    write_manifest(tmp_path, {})
    report = check_dataset(tmp_path)
    assert report.ok, report.format()
    assert (report.episodes_checked, report.frames_checked) == (2, 12) and "OK" in report.format()


@pytest.mark.parametrize("case", list(CASES))
def test_each_corruption_is_reported_and_refused(tmp_path, case):
    corrupt, code, text, at_open = CASES[case]
    bad = _dataset(tmp_path)
    corrupt(bad)
    report = check_dataset(tmp_path)
    assert not report.ok and list(report.broken) == [bad.name], report.format()
    reasons = report.reasons(bad.name)
    assert any(r.startswith(code + ":") and text in r for r in reasons), reasons
    assert bad.name in report.format()
    # the loader never trains on it: it raises, naming the file and the problem
    with pytest.raises(BrokenEpisodeError) as exc:
        ds = ClipDataset(tmp_path, split=None, clip_len=3, stride=1)
        assert not at_open, "should have been refused when the episode was first opened"
        for k in range(len(ds)):
            ds[k]
    assert exc.value.path == str(bad) and bad.name in str(exc.value)
    assert any(r.startswith(code + ":") for r in exc.value.reasons), exc.value.reasons


def test_missing_frame_is_detected(tmp_path):
    write_episode(tmp_path, synthetic_record(episode_id=GOOD, n=6))
    dropped = synthetic_record(episode_id=BAD, n=7).select_frames([0, 1, 2, 4, 5, 6])
    path = write_episode(tmp_path, dropped, validate=False)
    report = check_dataset(tmp_path)
    (reason,) = report.reasons(path.name)
    assert reason.startswith("timestamps:") and "1 missing frame(s) between frames 2 and 3" in reason
    with pytest.raises(BrokenEpisodeError, match="episode_000011.h5.*missing frame"):
        ClipDataset(tmp_path, split=None, clip_len=2)


def test_lead_pixel_count_and_stale_manifest(tmp_path):
    rec = synthetic_record(episode_id=BAD, n=4)
    rec.lead_visible_px = rec.lead_visible_px + np.array([0, 0, 5, 0], np.int32)
    write_episode(tmp_path, rec)
    write_manifest(tmp_path, {})
    write_episode(tmp_path, synthetic_record(episode_id=GOOD, n=4))  # written after the manifest
    (tmp_path / "episodes" / "episode_000012.h5.tmp").write_bytes(b"x")
    report = check_dataset(tmp_path)
    assert report.reasons(episode_path(tmp_path, BAD).name) == [
        "values: lead_visible_px differs from the count of instance_id == 1 pixels at frame(s) 2"]
    assert len(report.dataset_problems) == 1 and "1 not in the manifest" in report.dataset_problems[0]
    assert report.partial_files == ["episode_000012.h5.tmp"] and not report.ok
