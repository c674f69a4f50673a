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
    assert s["lead_stops"]["frames"] == 10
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


def test_summary_counts_the_lead_stops_a_recording_holds_and_misses(tmp_path):
    phases = [{"speed_mps": 5.0, "accel_mps2": 1.0, "duration_s": 10.0},  # at rest at t = 12 s
              {"speed_mps": 0.0, "accel_mps2": 2.5, "duration_s": 6.0}]
    for eid, t0 in ((0, 1.0), (1, 11.7)):  # recorded 1.0-1.5 s (misses the stop), 11.7-12.2 s (holds it)
        rec = synthetic_record(episode_id=eid, n=6)
        rec.spec = {**rec.spec, "lead_phases": phases, "lead_initial_speed_mps": 0.0, "duration_s": 30.0}
        rec.t_s = np.round(t0 + 0.1 * np.arange(6), 6)
        rec.lead_speed_mps = np.where(rec.t_s >= 12.0, 0.0, 5.0)
        write_episode(tmp_path, rec)
    st = dataset_summary(tmp_path)["lead_stops"]
    assert st["episodes_lead_stops"] == 2 and st["episodes_stop_recorded"] == 1
    assert st["frames_lead_stopped"] == 3 and np.isclose(st["fraction_frames_lead_stopped"], 3 / 12)
