"""dataset_summary counts and distributions; the sample sheet is a PNG with projected labels."""

import math

import numpy as np
import pytest

from fisheye_follow.camera import default_rig
from fisheye_follow.data import write_episode
from fisheye_follow.data.schema import default_camera_dict, synthetic_record
from fisheye_follow.data.show import dataset_summary, rig_from_camera_dict, write_sample_sheet


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    root = tmp_path_factory.mktemp("show")
    write_episode(root, synthetic_record(episode_id=0, n=6, split="train"))
    rec = synthetic_record(episode_id=1, n=4, split="test", scenario="curve")
    rec.conditions = {"time_of_day": "night", "rain": 0.5}
    rec.tags = ["night"]
    write_episode(root, rec)
    return root


def test_summary_counts_and_distributions(root):
    s = dataset_summary(root)
    assert s["episodes"] == {"train": 1, "test": 1} and s["frames"] == {"train": 6, "test": 4}
    assert np.isclose(s["duration_s"]["train"], 0.6)
    assert s["by_scenario"]["curve"]["frames"] == {"test": 4}
    assert s["by_tag"]["synthetic"]["episodes"] == {"train": 1} and s["by_tag"]["night"]["episodes"] == {"test": 1}
    assert s["by_condition"]["time_of_day"] == {"day": {"train": 1}, "night": {"test": 1}}
    assert s["by_condition"]["rain"]["max"] == 0.5 and s["by_condition"]["rain"]["n"] == 2
    assert np.isclose(s["distributions"]["ego_speed_mps"]["all"]["p50"], 5.0)
    assert s["distributions"]["gap_m"]["all"]["n"] == 10
    assert s["lead_visibility"]["train"]["fraction_frames_visible"] == 1.0
    assert s["broken"] == {}


def test_rig_from_camera_dict_matches_the_default_rig():
    rig = rig_from_camera_dict(default_camera_dict((384, 224)))
    ref = default_rig().resized(384, 224)
    assert rig.camera.size == (384, 224) and math.isclose(rig.mount.pitch_rad, math.radians(10.0))
    pts = np.array([[8.0, 0.0, 0.0], [6.0, 2.0, 0.0], [20.0, -3.0, 0.5]])
    uv, ok = rig.project_vehicle_points(pts)
    uv_ref, ok_ref = ref.project_vehicle_points(pts)
    assert ok.all() and np.allclose(uv, uv_ref)


def test_sample_sheet_is_written(root, tmp_path):
    out = write_sample_sheet(root, tmp_path / "sheet.png", n=3, seed=0)
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    again = write_sample_sheet(root, tmp_path / "again.png", n=3, seed=0)
    assert again.read_bytes() == data  # the seed fixes the samples (and the picture)
