"""The benchmark report: built from a real (short) run, opened in headless Chromium."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess

import numpy as np
import pytest
import torch

from fisheye_follow.cli import main
from fisheye_follow.eval.report import compare_runs, markdown_tables_to_html, write_report

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def test_markdown_tables_become_html_tables():
    md = "## Table I\n\n| agent | avg |\n|---|---|\n| e2e | 0.10 |\n| <x> | 1 |\n\ntext"
    out = markdown_tables_to_html(md)
    assert out.count("<table>") == 1 and "<h3>Table I</h3>" in out
    assert "<th>agent</th>" in out and "<td>0.10</td>" in out and "---" not in out
    assert "&lt;x&gt;" in out and "<p>text</p>" in out


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """The benchmark runner on one scenario (the expert, with its pictures and video)."""
    from fisheye_follow.agents.expert import ExpertAgent
    from fisheye_follow.eval.benchmark import evaluate

    out = tmp_path_factory.mktemp("bench")
    evaluate(ExpertAgent, ["brake_3.5"], 1, out, progress=False, video_s=2.0)
    return out


def test_evaluate_writes_results_tables_pictures_video_and_report(short_run):
    res = json.loads((short_run / "results.json").read_text())
    assert res["agent"] == "expert" and res["runs"][0]["collision"] is None
    for f in ("tables.md", "brake_3.5_trajectory.png", "brake_3.5_errors.png", "brake_3.5.mp4", "index.html"):
        assert (short_run / f).stat().st_size > 500, f
    assert "| expert | brake_3.5 |" in (short_run / "tables.md").read_text()
    import cv2

    cap = cv2.VideoCapture(str(short_run / "brake_3.5.mp4"))
    n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    ok, frame = cap.read()
    assert ok and n == 40  # 2 s at 20 Hz
    assert frame.shape[:2] == (224, 3 * 384 + 2 * 2)  # three camera-size panels side by side
    page = (short_run / "index.html").read_text()
    assert "Table III: braking" in page and 'src="brake_3.5_trajectory.png"' in page and "brake_3.5.mp4" in page


def _open_in_chromium(page, tmp_path):
    if CHROMIUM is None:
        if os.environ.get("FF_REQUIRE_BROWSER"):
            pytest.fail("chromium is not installed (CI installs Debian's chromium package)")
        pytest.skip("chromium not installed (apt-get install chromium)")
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={tmp_path / 'profile'}", "--allow-file-access-from-files",
           "--virtual-time-budget=5000", "--dump-dom", page.resolve().as_uri()]
    dom = subprocess.run(cmd, capture_output=True, text=True, timeout=90).stdout
    shot = tmp_path / "shot.png"
    subprocess.run(cmd[:-2] + [f"--screenshot={shot}", "--window-size=1200,1600", page.resolve().as_uri()],
                   capture_output=True, timeout=90)
    return dom, shot


def test_report_opens_in_a_real_browser_with_every_picture_decoded(short_run, tmp_path):
    dom, shot = _open_in_chromium(write_report(short_run), tmp_path)
    m = re.search(r'data-images-loaded="(\d+)/(\d+)"', dom)
    assert m, dom[:500]
    loaded, total = int(m.group(1)), int(m.group(2))
    assert total == 2 and loaded == total
    assert "Table I: following errors" in dom and "<video" in dom
    import cv2

    img = cv2.imread(str(shot))
    assert img is not None and img.shape[0] > 500
    assert np.std(img) > 10  # not a blank page


def test_compare_puts_agents_in_one_table_and_the_cli_reports_missing_runs(short_run, tmp_path, capsys):
    md, page = compare_runs([short_run, short_run], tmp_path / "cmp")
    assert md.count("| expert |") >= 1 and "| expert (" in md
    assert page.is_file() and "index.html" in page.read_text()
    assert main(["compare", str(short_run), "--out", str(tmp_path / "cmp2")]) == 0
    assert "Table I" in capsys.readouterr().out
    assert main(["compare", str(tmp_path / "nothing"), "--out", str(tmp_path / "cmp3")]) == 2
    assert "no results.json" in capsys.readouterr().err


def test_the_evaluate_command_passes_its_options_to_the_runner(monkeypatch, tmp_path):
    import fisheye_follow.eval.benchmark as bench

    seen = {}

    def fake_evaluate(make, scenarios, seeds, out, **kw):
        seen.update(scenarios=scenarios, seeds=seeds, agent=make().name, **kw)
        out.mkdir(parents=True, exist_ok=True)
        (out / "tables.md").write_text("| t |\n")
        return {"runs": [{"collision": None}]}

    monkeypatch.setattr(bench, "evaluate", fake_evaluate)
    threads = torch.get_num_threads()
    try:
        assert main(["evaluate", "--agent", "expert", "--scenarios", "u_turn", "--seeds", "2", "--video-s", "0",
                     "--threads", "1", "--out", str(tmp_path / "e")]) == 0
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(threads)
    assert seen == {"scenarios": ["u_turn"], "seeds": 2, "agent": "expert", "video_s": 0.0, "resume": False,
                    "identity": {"agent": "expert", "checkpoint": "shipped", "supervisor": True, "backend": "torch"},
                    "workers": 1, "worker_threads": 1}
    assert main(["evaluate", "--agent", "expert", "--scenarios", "u_turn", "--workers", "3", "--threads", "2",
                 "--out", str(tmp_path / "g")]) == 0
    torch.set_num_threads(threads)
    assert (seen["workers"], seen["worker_threads"]) == (3, 2)
    assert main(["evaluate", "--agent", "expert", "--threads", "0", "--out", str(tmp_path / "f")]) == 2
    assert main(["evaluate", "--agent", "expert", "--workers", "0", "--out", str(tmp_path / "f")]) == 2


def test_episodes_in_worker_processes_are_the_runs_of_one_process(tmp_path):
    from fisheye_follow.agents.expert import ExpertAgent
    from fisheye_follow.eval.benchmark import evaluate

    me = {"agent": "expert", "checkpoint": "none"}
    kw = dict(progress=False, plots=False, identity=me)
    one = evaluate(ExpertAgent, ["brake_3.5", "brake_5"], 1, tmp_path / "one", **kw)
    two = evaluate(ExpertAgent, ["brake_3.5", "brake_5"], 1, tmp_path / "two", workers=2, **kw)

    def without_times(runs):
        return [{k: v for k, v in r.items() if not k.startswith("rt_")} for r in runs]

    assert [r["scenario"] for r in two["runs"]] == ["brake_3.5", "brake_5"]
    assert without_times(two["runs"]) == without_times(one["runs"])
    with pytest.raises(ValueError, match="identity"):
        evaluate(ExpertAgent, ["brake_5"], 2, tmp_path / "three", progress=False, plots=False, workers=2)


def test_runs_are_kept_per_episode_merged_by_identity_and_resumed(tmp_path):
    from fisheye_follow.agents.expert import ExpertAgent
    from fisheye_follow.eval.benchmark import evaluate

    me = {"agent": "expert", "checkpoint": "none"}
    evaluate(ExpertAgent, ["brake_3.5"], 1, tmp_path, progress=False, plots=False, identity=me)
    # a second process on another scenario of the suite, same agent: the table gathers both
    res = evaluate(ExpertAgent, ["brake_5"], 1, tmp_path, progress=False, plots=False, identity=me)
    assert [r["scenario"] for r in res["runs"]] == ["brake_3.5", "brake_5"]
    assert "| expert | brake_3.5 |" in (tmp_path / "tables.md").read_text()

    def must_not_run():
        raise AssertionError("a finished episode was run again")

    again = evaluate(must_not_run, ["brake_3.5", "brake_5"], 1, tmp_path, progress=False, plots=False, identity=me,
                     resume=True)
    assert again["runs"] == res["runs"]
    # another checkpoint in the same directory neither resumes from nor mixes with those runs
    other = evaluate(ExpertAgent, ["brake_5"], 1, tmp_path, progress=False, plots=False,
                     identity={"agent": "expert", "checkpoint": "other"}, resume=True)
    assert [r["scenario"] for r in other["runs"]] == ["brake_5"]
    mine = evaluate(must_not_run, ["brake_5"], 1, tmp_path, progress=False, plots=False, identity=me, resume=True)
    assert mine["runs"] == res["runs"]  # both kept side by side


def test_tables_say_over_how_many_runs_each_mean_is():
    from fisheye_follow.eval.benchmark import summarise, tables_markdown

    def run(seed, collision, pbd):
        return {"scenario": "brake_5", "seed": seed, "avg_long_m": 1.0, "max_long_m": 2.0 + seed, "avg_lat_m": 0.1,
                "max_lat_m": 0.2, "uj_per_km": 10.0, "pbd_m": pbd, "collision": collision, "tracking_kept": not collision,
                "rt_median_ms": 30.0, "rt_p99_ms": 40.0}

    s = summarise([run(0, None, 2.0), run(1, "lead", None), run(2, None, 3.0)])
    assert s["brake_5"]["seeds"] == 3 and s["brake_5"]["collisions"] == 1
    assert s["brake_5"]["pbd_m"] == 2.5  # the mean over the runs that stopped without a collision
    md = tables_markdown({"e2e": s})
    assert "| e2e | brake_5 | 30.0 / 40.0 | 10.0 | 3.00 | 2.50 | 1 / 3 |" in md


def test_an_episode_that_fails_in_a_worker_fails_the_evaluation(tmp_path):
    from fisheye_follow.agents.expert import ExpertAgent
    from fisheye_follow.eval.benchmark import evaluate

    with pytest.raises(Exception, match="unknown scenario"):  # raised in the worker, re-raised here
        evaluate(ExpertAgent, ["brake_3.5", "no_such_scenario"], 1, tmp_path, progress=False, plots=False,
                 identity={"agent": "expert", "checkpoint": "none"}, workers=2)
