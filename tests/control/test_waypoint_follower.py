"""The waypoint controller: implied speeds, and closing the loop on the expert's own plans."""

import numpy as np

from fisheye_follow.agents.expert import ExpertPlanFollower
from fisheye_follow.control.waypoint_follower import WaypointFollower, implied_speeds
from fisheye_follow.eval.closed_loop import run_episode


def test_implied_speeds_and_commands():
    wp = np.stack([np.arange(1, 11) * 1.5, np.zeros(10)], 1)  # 5 m/s straight ahead
    np.testing.assert_allclose(implied_speeds(wp), 5.0)
    f = WaypointFollower()
    assert abs(f.command(wp, 5.0).accel_mps2) < 1e-9 and abs(f.command(wp, 5.0).steer_rad) < 1e-9
    assert f.command(wp, 3.0).accel_mps2 > 0 and f.command(wp, 7.0).accel_mps2 < 0
    left = np.stack([np.arange(1, 11) * 1.5, 0.02 * (np.arange(1, 11) * 1.5) ** 2], 1)
    assert f.command(left, 5.0).steer_rad > 0
    stop = np.zeros((10, 2))
    assert f.command(stop, 0.0).accel_mps2 < 0  # plan says stand: hold the brake


def test_expert_plans_driven_by_the_controller_follow_the_lead():
    for name in ("roundabout", "brake_3.5"):
        m = run_episode(ExpertPlanFollower(), name, seed=0, render=False).metrics
        assert m.collision is None and m.tracking_kept
        assert m.max_lat_m < 0.3 and m.max_long_m < 1.6, (name, m)
