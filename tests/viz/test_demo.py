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


def _demo_args(*argv):
    from fisheye_follow.cli import build_parser

    return build_parser().parse_args(["demo", *argv])


def test_the_demo_runs_the_network_on_onnxruntime_on_one_thread_where_it_is_installed(monkeypatch, capsys):
    import sys

    from fisheye_follow.cli import _demo_backend

    args = _demo_args()
    assert args.backend == "auto" and args.threads is None
    _demo_backend(args)
    assert (args.backend, args.threads) == ("onnxruntime", 1)
    args = _demo_args("--threads", "2")  # a thread count given is kept
    _demo_backend(args)
    assert (args.backend, args.threads) == ("onnxruntime", 2)
    args = _demo_args("--backend", "onnxruntime")
    _demo_backend(args)
    assert args.threads == 1
    for agent in ("expert", "rule-based"):  # no network: PyTorch, threads left alone
        args = _demo_args("--agent", agent)
        _demo_backend(args)
        assert (args.backend, args.threads) == ("torch", None)
    args = _demo_args("--agent", "multi-stage")
    _demo_backend(args)
    assert args.backend == "onnxruntime"
    monkeypatch.setitem(sys.modules, "onnxruntime", None)  # not installed: import fails
    args = _demo_args()
    _demo_backend(args)
    assert (args.backend, args.threads) == ("torch", None)
    assert "onnxruntime is not installed" in capsys.readouterr().out
