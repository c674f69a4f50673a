"""The rule-based baseline: its simulated sensor, trail fit and gap filter, and a short closed loop."""

import math
from types import SimpleNamespace

import numpy as np

from fisheye_follow.agents.base import PrivilegedInfo
from fisheye_follow.agents.rule_based import (GapFilter, LeadSensor, RuleBasedAgent, gaussian_smooth,
                                              local_quadratic_fit)
from fisheye_follow.eval.benchmark import make_agent
from fisheye_follow.eval.closed_loop import run_episode
from fisheye_follow.sim.vehicle_dynamics import VehicleState


def test_sensor_noise_is_about_0_15_m_and_replays_after_reset():
    p = SimpleNamespace(ego=VehicleState(1.0, 2.0, 0.5), lead=VehicleState(1.0 + 10 * math.cos(0.5),
                                                                          2.0 + 10 * math.sin(0.5), 0.6, 4.0))
    sensor = LeadSensor()
    first = [sensor.measure(p) for _ in range(2000)]
    poses = np.array([m[0] for m in first])
    assert all(m[1] == 4.0 for m in first)  # V2V speed: exact
    np.testing.assert_allclose(poses[:, :2].mean(0), [10.0, 0.0], atol=0.02)
    np.testing.assert_allclose(poses[:, :2].std(0), [0.15, 0.15], rtol=0.1)
    assert 0.005 < np.std(poses[:, 2] - 0.1) < 0.05
    sensor.reset()
    assert np.array_equal(np.array([sensor.measure(p)[0] for _ in range(5)]), poses[:5])


def test_each_scenario_seed_draws_its_own_sensor_noise_and_replays_it():
    p = SimpleNamespace(ego=VehicleState(0.0, 0.0, 0.0), lead=VehicleState(8.0, 0.0, 0.0, 4.0))
    agent = RuleBasedAgent()

    def noise(seed):
        agent.seed_episode(seed)
        agent.reset()
        return np.array([agent.sensor.measure(p)[0] for _ in range(5)])

    a0, a1 = noise(0), noise(1)
    assert not np.allclose(a0, a1)
    assert np.array_equal(noise(0), a0) and np.array_equal(noise(1), a1)
    default = LeadSensor()
    assert np.array_equal(a0, np.array([default.measure(p)[0] for _ in range(5)]))  # seed 0: as before


def test_trail_fit_on_a_noisy_circle():
    """0.15 m noise on samples of a 9 m circle (U-turn size): the fit is within centimetres and
    its curvature is about 1/9."""
    rng = np.random.default_rng(1)
    r = 9.0
    s = np.arange(0.0, 25.0, 0.2)
    xy = np.stack([r * np.sin(s / r), r - r * np.cos(s / r)], 1) + 0.15 * rng.standard_normal((len(s), 2))
    q = np.arange(3.0, 22.0, 0.25)
    fit, d = local_quadratic_fit(s, xy, q, sigma_m=2.0)
    truth = np.stack([r * np.sin(q / r), r - r * np.cos(q / r)], 1)
    assert np.sqrt(np.mean(np.sum((fit - truth) ** 2, 1))) < 0.06
    heading = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    kappa = gaussian_smooth(np.gradient(heading, 0.25), 0.25, 3.0)
    assert abs(np.median(kappa[8:-8]) - 1 / r) < 0.01


def test_gap_filter_learns_the_wheel_speed_scale_error():
    rng = np.random.default_rng(2)
    f = GapFilter()
    gap, v_true, scale = 7.0, 5.0, 1.01
    for k in range(600):
        v_lead = 5.0 + 0.3 * math.sin(0.2 * k * 0.05)
        gap += (v_lead - v_true) * 0.05
        est = f.update(gap + 0.15 * rng.standard_normal(), v_lead, scale * v_true, 0.05)
    assert abs(f.speed_scale_error - 0.01) < 0.003
    assert abs(est - gap) < 0.08
    assert abs(f.true_speed(scale * v_true) - v_true) < 0.02


class _NoPathNoRoute:
    """Hands the rule-based agent observations whose privileged block has no driven path and no
    route, so the closed loop proves it uses neither."""

    privileged = True

    def __init__(self, agent):
        self.agent = agent
        self.name = agent.name

    def reset(self):
        self.agent.reset()

    def step(self, obs):
        p = obs.privileged
        obs.privileged = PrivilegedInfo(ego=p.ego, lead=p.lead, lead_driven_path=None, lead_route=None,
                                        lead_route_s=math.nan)
        return self.agent.step(obs)


def test_short_closed_loop_u_turn():
    """The U-turn scenario (27 s, a 180 degree turn at 3.5 m/s): no collision, lateral and gap
    errors bounded, the MPC never falls back."""
    agent = make_agent("rule-based")
    assert isinstance(agent, RuleBasedAgent)
    res = run_episode(_NoPathNoRoute(agent), "u_turn", 0)
    m = res.metrics
    assert m.collision is None and m.tracking_kept
    assert m.avg_lat_m < 0.12 and m.max_lat_m < 0.35  # it drives 0.05 / 0.19 m
    assert m.avg_long_m < 0.25 and m.max_long_m < 0.6  # 0.12 / 0.29 m
    assert agent.fallbacks == 0
    assert np.median(agent.mpc.solve_times_s) < 0.02
