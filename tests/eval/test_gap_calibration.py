"""The calibration of the network's gap: the fit, the steps it uses, and the config it writes."""

import numpy as np
import pytest

from fisheye_follow.agents.e2e import read_supervisor_fields
from fisheye_follow.eval.gap_calibration import calibration_pairs, calibration_yaml, fit_gap_calibration


def _row(t_s=5.0, gap=6.0, net=6.3, net_y=0.0, cells=30):
    return {"t_s": t_s, "gap_m": gap, "net_gap_m": net, "net_y_m": net_y, "mask_cells": cells}


def test_the_fit_recovers_a_known_line_and_reports_the_errors_before_and_after():
    rng = np.random.default_rng(0)
    true = rng.uniform(2.0, 10.0, 400)
    net = (true + 0.4) / 0.95 + rng.normal(0.0, 0.05, true.shape)  # reads long, more so far away
    cal = fit_gap_calibration(net, true)
    assert cal.scale == pytest.approx(0.95, abs=0.01) and cal.offset_m == pytest.approx(-0.4, abs=0.05)
    assert cal.steps == 400 and cal.raw_mean_abs_m > 0.4 and cal.fitted_mean_abs_m < 0.06


def test_only_steps_where_both_gaps_mean_the_same_are_fitted():
    rows = [_row(), _row(t_s=1.0), _row(cells=0), _row(net=None), _row(net=float("nan")),
            _row(net_y=0.8), _row(gap=0.5), _row(gap=14.0), _row(gap=3.0, net=3.1)]
    net, true = calibration_pairs(rows)
    assert net.tolist() == [6.3, 3.1] and true.tolist() == [6.0, 3.0]


def test_too_few_distinct_steps_are_an_error():
    from fisheye_follow.errors import FisheyeFollowError

    with pytest.raises(FisheyeFollowError, match="usable steps"):
        fit_gap_calibration(np.array([6.0, 6.0]), np.array([5.8, 5.9]))


def test_the_written_config_sets_the_calibration_as_a_supervisor_config(tmp_path):
    cal = fit_gap_calibration(np.array([2.0, 4.0, 6.0]), np.array([1.9, 3.8, 5.7]))
    path = tmp_path / "cal.yaml"
    path.write_text(calibration_yaml(cal, ["random_90001 (seed 0)"]))
    fields = read_supervisor_fields(path)
    assert fields == {"net_gap_scale": pytest.approx(0.95), "net_gap_offset_m": pytest.approx(0.0, abs=1e-9)}
    assert "random_90001" in path.read_text()


def test_the_default_calibration_scenarios_are_drawn_by_no_generated_episode():
    from fisheye_follow.cli import build_parser
    from fisheye_follow.data.generate import DRAW_SEED_STEP, MAX_TAG_DRAWS, episode_seed

    args = build_parser().parse_args(["calibrate-gap", "--out", "x.yaml"])
    seeds = {int(name.split("_")[1]) for name in args.scenarios}
    drawn = {episode_seed(base, ep) + d * DRAW_SEED_STEP for base in range(10) for ep in range(5000)
             for d in range(MAX_TAG_DRAWS)}
    assert len(seeds) == 6 and not seeds & drawn
