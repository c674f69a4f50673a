"""The demo (the README's main job) on one short scenario: the shipped checkpoint drives, and the
table, plots, video and report are written."""

import cv2

from fisheye_follow.viz.demo import run_demo


def test_demo_writes_the_report(tmp_path, capsys):
    assert run_demo(tmp_path, scenarios=("u_turn",), video_s=1.0) == 0  # e2e, shipped checkpoint, no collision
    out = capsys.readouterr().out
    assert "| u_turn |" in out and "report:" in out
    assert (tmp_path / "results.md").read_text().count("| u_turn |") == 1
    assert "e2e closed loop" in (tmp_path / "results.md").read_text()
    assert "Table II" in (tmp_path / "index.html").read_text()
    for name in ("u_turn_trajectory.png", "u_turn_errors.png"):
        assert cv2.imread(str(tmp_path / name)) is not None
    cap = cv2.VideoCapture(str(tmp_path / "u_turn.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) >= 19
