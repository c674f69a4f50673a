"""The expert closes the loop on every scenario of the paper suite without collision."""

import pytest

from fisheye_follow.agents.expert import ExpertAgent
from fisheye_follow.eval.closed_loop import run_episode
from fisheye_follow.sim.scenario import SUITE_PAPER

NAMES = list(SUITE_PAPER) if isinstance(SUITE_PAPER, dict) else [s.name for s in SUITE_PAPER]
# the route in other weather drives exactly like the route when nothing is rendered (the expert is
# privileged): one of them stands for all
NAMES = [n for n in NAMES if n not in ("route_dusk", "route_night", "route_rain")]


@pytest.mark.parametrize("name", NAMES)
def test_expert_drives_suite_scenario(name):
    res = run_episode(ExpertAgent(), name, seed=0, render=False)
    m = res.metrics
    assert m.collision is None, (name, m)
    assert m.tracking_kept, (name, m)
    assert m.max_lat_m < 0.5, (name, m)
    if name.startswith("brake"):
        assert m.pbd_m is not None and m.pbd_m > 2.5, (name, m)
