"""The multi-stage baseline: the planner's features, its training, the agent in a closed loop."""

import math

import numpy as np
import pytest
import torch

from fisheye_follow.agents.base import Observation
from fisheye_follow.agents.multi_stage import MultiStageAgent
from fisheye_follow.agents.planner import (DEFAULT_PLANNER_PATH, LeadTrail, PlannerConfig, PlannerNet, load_planner,
                                           resample_trail, train_planner)
from fisheye_follow.camera import default_rig
from fisheye_follow.errors import FisheyeFollowError
from fisheye_follow.model.config import config_from_dict
from fisheye_follow.model.network import FollowNet
from fisheye_follow.protocol import N_WAYPOINTS
from fisheye_follow.sim.odometry import OdometryReading

TINY = {"image_size": [128, 96], "feature_channels": 16, "bev_x_m": [-4.0, 20.0], "bev_y_m": [-12.0, 12.0],
        "bev_cell_m": 1.0, "bev_channels": 8, "frame_embedding": 64, "fusion_hidden": 64, "planner_hidden": 32,
        "depth_bins": 24, "depth_step_m": 1.0, "mask_threshold": 0.05, "sampler_sigma_m": 0.5}


def test_straight_trail_gives_points_straight_behind_the_lead():
    cfg = PlannerConfig()
    trail = LeadTrail(cfg)
    v, gap, dt = 5.0, 10.0, 0.05
    for k in range(60):  # 3 s at 20 Hz, both cars straight along x at 5 m/s
        t = k * dt
        trail.add(t, (v * t, 0.0, 0.0), (gap, 0.0))
    f = trail.features((v * t, 0.0, 0.0), (gap, 0.0, 0.0), v, v)
    assert f.shape == (cfg.n_features,) and f.dtype == np.float32
    k = cfg.n_trail
    pts = f[:2 * k].reshape(k, 2)
    np.testing.assert_allclose(pts[:, 0], gap - cfg.trail_spacing_m * np.arange(k), atol=0.05)
    np.testing.assert_allclose(pts[:, 1], 0.0, atol=1e-6)
    assert f[2 * k] == pytest.approx((k - 1) * cfg.trail_spacing_m)  # all of it observed, no padding
    np.testing.assert_allclose(f[2 * k + 1:], [gap, 0.0, 0.0, v, v, 0.0], atol=1e-6)


def test_short_trail_is_padded_towards_the_ego():
    cfg = PlannerConfig()
    trail = LeadTrail(cfg)
    trail.add(0.0, (0.0, 0.0, 0.0), (9.0, 0.0))  # one sighting only
    f = trail.features((0.0, 0.0, 0.0), (9.0, 0.0, 0.0), 3.0, 2.0)
    pts = f[:2 * cfg.n_trail].reshape(-1, 2)
    np.testing.assert_allclose(pts[:, 0], 9.0 - cfg.trail_spacing_m * np.arange(cfg.n_trail), atol=1e-5)
    np.testing.assert_allclose(pts[:, 1], 0.0, atol=1e-6)
    assert f[2 * cfg.n_trail] == 0.0
    # an L-shaped polyline: arc-length resampling follows the corner, then pads towards the origin
    out, length = resample_trail(np.array([[6.0, 3.0], [6.0, 0.0], [4.0, 0.0]]), 1.5, 6)
    assert length == pytest.approx(5.0)
    np.testing.assert_allclose(out[:4], [[6, 3], [6, 1.5], [6, 0], [4.5, 0]], atol=1e-9)
    np.testing.assert_allclose(out[4:], [[3.0, 0.0], [1.5, 0.0]], atol=1e-9)


def test_a_standing_lead_does_not_grow_the_trail():
    trail = LeadTrail(PlannerConfig())
    rng = np.random.default_rng(0)
    for k in range(200):  # 10 s of a lead standing 8 m ahead, perceived with 0.1 m jitter
        trail.add(0.05 * k, (0.0, 0.0, 0.0), (8.0, 0.0) + 0.1 * rng.standard_normal(2))
    assert len(trail) <= 3


def test_off_fit_measures_a_position_against_the_trails_line_extrapolated():
    """A lead driving north at 4 m/s, seen from a car that stands at (10, 0) facing north (yaw 90 deg):
    where the fit extrapolates it 0.5 s on is 0 m off the fit, 3 m to the car's left is 3 m off."""
    trail = LeadTrail(PlannerConfig())
    assert trail.off_fit_m(0.0, (0.0, 0.0, 0.0), (1.0, 0.0)) is None
    car = (10.0, 0.0, math.pi / 2)
    for k in range(10):
        t = 0.05 * k
        trail.add(t, car, (8.0 + 4.0 * t, 0.0))
    t = 0.45 + 0.5
    assert trail.off_fit_m(t, car, (8.0 + 4.0 * t, 0.0)) == pytest.approx(0.0, abs=1e-6)
    assert trail.off_fit_m(t, car, (8.0 + 4.0 * t, 3.0)) == pytest.approx(3.0, abs=1e-6)
    trail.reset()
    assert trail.off_fit_m(t, car, (1.0, 0.0)) is None


def test_train_planner_reduces_its_loss(tiny_dataset, tmp_path):
    out = tmp_path / "planner.pt"
    m = train_planner(tiny_dataset, out, steps=120, batch=64, draws=1, progress=False)
    assert m["loss_last"] < 0.5 * m["loss_first"]
    assert {"train", "test", "test_clean_inputs"} <= set(m) and math.isfinite(m["test"]["ade_m"])
    net, ckpt = load_planner(out)
    assert ckpt["metrics"]["steps"] == 120 and net.cfg == PlannerConfig()
    with pytest.raises(FisheyeFollowError):
        load_planner(tmp_path / "missing.pt")


def test_the_shipped_planner_loads_and_is_small():
    assert DEFAULT_PLANNER_PATH.exists() and DEFAULT_PLANNER_PATH.stat().st_size < 2_000_000
    net, ckpt = load_planner()
    f = LeadTrail(net.cfg).features((0.0, 0.0, 0.0), (10.0, 0.0, 0.0), 4.0, 4.0)
    wp = net.plan(f)
    assert wp.shape == (N_WAYPOINTS, 2) and np.isfinite(wp).all()
    assert 0 < wp[0, 0] < wp[-1, 0] and abs(wp[-1, 1]) < 1.0  # straight ahead, moving forward


def _frames(n, seed=0):
    rng = np.random.default_rng(seed)
    base = rng.integers(40, 200, (96, 128, 3)).astype(np.uint8)
    for k in range(n):
        yield np.roll(base, k, axis=1), 0.05 * k, (0.25 * k, 0.0, 0.0)


@pytest.mark.parametrize("perception_only", [False, True])
def test_multi_stage_agent_drives_a_few_steps(perception_only):
    torch.manual_seed(0)
    net = FollowNet(config_from_dict({"model": {**TINY, "perception_only": perception_only}}).model,
                    default_rig()).eval()
    torch.manual_seed(1)
    agent = MultiStageAgent(net, PlannerNet(PlannerConfig(hidden=32)))
    assert agent.name == "multi-stage" and not agent.privileged
    cmds = []
    for img, t, pose in _frames(12):
        obs = Observation(t_s=t, image=img, odometry=OdometryReading(t, 5.0, 0.0, pose))
        cmds.append(agent.step(obs))
        assert agent.last_output.lead_pose is not None
        assert (agent.last_output.waypoints is None) == perception_only  # the engine needs no waypoints
    assert all(math.isfinite(c.accel_mps2) and math.isfinite(c.steer_rad) for c in cmds)
    assert agent.last_plan.shape == (N_WAYPOINTS, 2) and agent.last_features.shape == (agent.planner.cfg.n_features,)
    # a camera fault: no plan, the supervisor's slow-down, still a finite command
    c = agent.step(Observation(t_s=0.6, image=np.zeros((96, 128, 3), np.uint8),
                               odometry=OdometryReading(0.6, 5.0, 0.0, (3.0, 0.0, 0.0))))
    assert agent.interventions["fault"] == 1 and c.accel_mps2 < 0 and math.isfinite(c.steer_rad)
    agent.reset()
    assert len(agent.trail) == 0 and agent.interventions["fault"] == 0


def test_make_agent_defaults_to_the_shipped_perception_and_rejects_a_missing_one(tmp_path):
    from fisheye_follow.eval.benchmark import make_agent
    from fisheye_follow.model.shipped import SHIPPED_CHECKPOINT

    agent = make_agent("multi-stage")
    assert isinstance(agent, MultiStageAgent) and SHIPPED_CHECKPOINT.is_file()
    with pytest.raises(FisheyeFollowError, match="checkpoint"):
        make_agent("multi-stage", tmp_path / "missing.pt")
