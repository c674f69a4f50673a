"""The render, generate and dataset commands, end to end at a small size."""

import json
import subprocess
import sys

import cv2

CLI = [sys.executable, "-m", "fisheye_follow.cli"]


def test_render_writes_strip_topdown_and_video(tmp_path):
    out = tmp_path / "r"
    proc = subprocess.run(CLI + ["render", "--scenario", "u_turn", "--seed", "2", "--out", str(out), "--duration-s",
                                 "2", "--video-s", "1", "--size", "128", "96", "--strip-frames", "3"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    strip = cv2.imread(str(out / "strip.png"))
    assert strip.shape[0] == 3 * 96 + 2 * 2 and strip.shape[1] == 3 * 128 + 2 * 2  # 3 rows x 3 frames
    assert cv2.imread(str(out / "topdown.png")) is not None
    cap = cv2.VideoCapture(str(out / "video.mp4"))
    n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    assert 18 <= n <= 21
    summary = json.loads((out / "summary.json").read_text())
    assert summary["collision"] is None


def test_unknown_scenario_is_a_clear_error(tmp_path):
    proc = subprocess.run(CLI + ["render", "--scenario", "moon_base", "--out", str(tmp_path)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "moon_base" in proc.stderr


def test_generate_check_and_show(tmp_path):
    ds = tmp_path / "ds"
    proc = subprocess.run(CLI + ["generate", "--out", str(ds), "--frames", "16", "--frames-per-episode", "8",
                                 "--workers", "1", "--size", "128", "96"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "generated 2 episodes (16 frames)" in proc.stdout
    ok = subprocess.run(CLI + ["dataset", "check", str(ds)], capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stdout + ok.stderr
    ep = sorted((ds / "episodes").glob("*.h5"))[0]
    data = bytearray(ep.read_bytes())
    ep.write_bytes(bytes(data[: len(data) // 2]))  # truncate one episode
    bad = subprocess.run(CLI + ["dataset", "check", str(ds)], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 1 and ep.name in bad.stdout
    show = subprocess.run(CLI + ["dataset", "show", str(ds), "--out", str(tmp_path / "s.png")], capture_output=True,
                          text=True, timeout=120)
    assert show.returncode == 0, show.stderr
    assert cv2.imread(str(tmp_path / "s.png")) is not None
    bad_shard = subprocess.run(CLI + ["generate", "--out", str(ds), "--shard", "3"], capture_output=True, text=True,
                               timeout=60)
    assert bad_shard.returncode == 2 and "--shard must look like I/N" in bad_shard.stderr
