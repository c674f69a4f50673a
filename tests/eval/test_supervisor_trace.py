"""The supervisor trace: one row per step beside the truth, and its printed table."""

import json
import math

import pytest

from fisheye_follow.eval.supervisor_trace import COLUMNS, format_trace
from fisheye_follow.protocol import DT_S, straight_gap_m

from conftest import tiny_checkpoint


def test_the_trace_command_writes_a_row_per_step_until_the_stop_and_prints_the_table(tmp_path, capsys):
    from fisheye_follow.cli import main

    ckpt = tiny_checkpoint(tmp_path / "c.pt")
    out = tmp_path / "trace.json"
    base = ["trace", "--checkpoint", str(ckpt), "--scenario", "brake_3.5", "--until", "0.3", "--every", "0"]
    assert main(base + ["--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert sum(line.startswith("| ") for line in printed.splitlines()) == 1 + 6  # the header, a line a step
    rows = json.loads(out.read_text())["rows"]
    assert [round(r["t_s"] / DT_S) for r in rows] == [1, 2, 3, 4, 5, 6]
    for r in rows:
        assert r["net_gap_m"] == pytest.approx(straight_gap_m(r["net_x_m"], r["net_y_m"]))
        assert r["gap_m"] > 0 and r["mask_cells"] >= r["blob_cells"] >= 0
        # the lead's true pose in the ego frame: straight ahead on brake_3.5's straight road, where the
        # straight gap between the rear axles is the metric's gap along the path
        assert r["lead_x_m"] > 5.0 and abs(r["lead_y_m"]) < 0.3 and abs(r["lead_yaw_rad"]) < 0.05
        assert straight_gap_m(r["lead_x_m"], r["lead_y_m"]) == pytest.approx(r["gap_m"], abs=0.05)
        assert -math.pi <= r["net_yaw_rad"] <= math.pi
    assert all(r["gap_used_m"] is not None for r in rows)  # the guard ran every step
    # the ego's actual acceleration (the UJ metric's input) integrates to its speed
    v, a = [r["ego_v_mps"] for r in rows], [r["ego_accel_mps2"] for r in rows]
    assert v[-1] - v[0] == pytest.approx(sum(0.5 * (p + q) * DT_S for p, q in zip(a, a[1:])), abs=0.02)
    assert all(abs(r["ego_yaw_rad"]) < 0.1 for r in rows)  # brake_3.5 starts straight
    # the network alone: the guard never runs
    assert main(base + ["--no-supervisor", "--out", str(out)]) == 0
    assert all(r["gap_used_m"] is None for r in json.loads(out.read_text())["rows"])
    assert main(base + ["--no-supervisor", "--supervisor-config", str(tmp_path / "x.yaml")]) == 2
    assert "contradict" in capsys.readouterr().err
    # an ablation's agent checks its checkpoint as evaluate does
    assert main(base + ["--agent", "no-mask", "--no-supervisor"]) == 2
    assert "was trained with" in capsys.readouterr().err


def test_the_printed_trace_samples_the_rows_and_keeps_every_hard_brake():
    rows = [{k: 0.0 for k, _, _ in COLUMNS} | {"t_s": 0.05 * k, "lost_close": False, "standing_close": k == 3,
                                               "mask_cells": 5, "blob_cells": 4, "geometric_gap_m": None}
            for k in range(1, 41)]
    rows[24]["accel_mps2"] = -3.0  # t = 1.25 s
    lines = format_trace(rows, from_s=0.5, every_s=0.5).splitlines()[2:]
    assert [ln.split(" | ")[0] for ln in lines] == ["| 0.50", "| 1.00", "| 1.25", "| 1.50", "| 2.00"]
    assert " - " in lines[0]  # no geometric gap that step
    assert "yes" in format_trace(rows, every_s=0).splitlines()[2 + 2]  # standing at step 3


def test_trace_series_gives_e_long_on_d_star_and_the_metrics_jerk_events():
    from fisheye_follow.eval.metrics import uncomfortable_jerk_events
    from fisheye_follow.eval.plots import trace_series
    from fisheye_follow.protocol import FOLLOWING_POLICY

    # 4 s straight at 5 m/s, the acceleration stepping from 0 to -2 m/s^2 at 2 s (one event), 8 m behind
    n = 80
    rows = [{"t_s": (i + 1) * DT_S, "ego_v_mps": 5.0, "lead_v_mps": 5.0, "ego_yaw_rad": 0.0, "gap_m": 8.0,
             "ego_accel_mps2": 0.0 if i < 40 else -2.0, "accel_mps2": 0.0 if i < 39 else -2.0} for i in range(n)]
    s = trace_series(rows)
    assert s["e_long_m"] == pytest.approx(8.0 - FOLLOWING_POLICY.desired_gap_m(5.0))
    assert len(s["jerk_starts"]) == 1 and 36 <= s["jerk_starts"][0] <= 40
    assert len(s["jerk_starts"]) == uncomfortable_jerk_events(s["ego_a"], 0.0 * s["ego_a"])
    # a heading that turns at a steady rate is no event; one that starts turning at 5 m/s is (lateral)
    turning = [dict(r, ego_accel_mps2=0.0, ego_yaw_rad=0.0 if i < 40 else 0.4 * (i - 40) * DT_S)
               for i, r in enumerate(rows)]
    assert len(trace_series(turning)["jerk_starts"]) == 1
    steady = [dict(r, ego_accel_mps2=0.0, ego_yaw_rad=0.4 * i * DT_S) for i, r in enumerate(rows)]
    assert len(trace_series(steady)["jerk_starts"]) == 0


def test_the_trace_command_plots_its_trace_beside_stored_ones(tmp_path, capsys):
    from fisheye_follow.cli import main

    ckpt = tiny_checkpoint(tmp_path / "c.pt")
    base = ["trace", "--checkpoint", str(ckpt), "--scenario", "brake_3.5", "--until", "0.3"]
    stored = tmp_path / "before.json"
    assert main(base + ["--out", str(stored)]) == 0
    assert json.loads(stored.read_text())["supervisor"] == "the checkpoint's settings"  # (its label there)
    png = tmp_path / "plot.png"
    assert main(base + ["--plot", str(png), "--beside", str(stored)]) == 0
    assert f"plot: {png}" in capsys.readouterr().out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    # stored traces are checked before the episode runs
    assert main(base + ["--beside", str(stored)]) == 2
    assert "give --plot" in capsys.readouterr().err
    assert main(base + ["--seed", "1", "--plot", str(png), "--beside", str(stored)]) == 2
    assert "not of brake_3.5 seed 1" in capsys.readouterr().err
    (tmp_path / "bad.json").write_text("{}")
    assert main(base + ["--plot", str(png), "--beside", str(tmp_path / "bad.json")]) == 2
    assert "not a trace" in capsys.readouterr().err
