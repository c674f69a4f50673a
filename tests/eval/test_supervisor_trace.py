"""The supervisor trace: one row per step beside the truth, and its printed table."""

import json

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
