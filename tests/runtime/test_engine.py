"""The streaming engine: equal to the batch model, bounded memory, every camera fault handled."""

import math

import numpy as np
import pytest
import torch

from fisheye_follow.agents.base import Observation
from fisheye_follow.agents.e2e import E2EAgent
from fisheye_follow.camera import default_rig
from fisheye_follow.model.config import config_from_dict
from fisheye_follow.model.network import FollowNet
from fisheye_follow.runtime.engine import StreamingEngine
from fisheye_follow.sim.odometry import OdometryReading

TINY = {"image_size": [128, 96], "feature_channels": 16, "bev_x_m": [-4.0, 20.0], "bev_y_m": [-12.0, 12.0],
        "bev_cell_m": 1.0, "bev_channels": 8, "frame_embedding": 64, "fusion_hidden": 64, "planner_hidden": 32,
        "depth_bins": 24, "depth_step_m": 1.0, "mask_threshold": 0.05, "sampler_sigma_m": 0.5}


@pytest.fixture(scope="module")
def net():
    torch.manual_seed(0)
    return FollowNet(config_from_dict({"model": TINY}).model, default_rig()).eval()


def frames(n, seed=0):
    rng = np.random.default_rng(seed)
    base = rng.integers(40, 200, (96, 128, 3)).astype(np.uint8)
    for k in range(n):
        img = np.roll(base, k, axis=1)
        yield img, 0.05 * k, (0.25 * k, 0.0, 0.0)


def test_streaming_equals_the_batch_model(net):
    eng = StreamingEngine(net)
    imgs, poses = [], []
    for img, t, pose in frames(40):
        out = eng.step(img, t, pose)
        # an untrained network's lead estimate is noise: stand in a lead 8 m ahead for the sampler
        eng.lead_xy_odom, eng.lead_distance = np.array([pose[0] + 8.0, 0.0]), 8.0
        imgs.append(img)
        poses.append(pose)
    assert out.waypoints is not None and len(set(out.history_ids)) > 1
    # recompute the last step from scratch: every frame encoded in one batch
    x = torch.from_numpy(np.stack(imgs)).permute(0, 3, 1, 2).float() / 255
    with torch.no_grad():
        bev = net.encode_frame(x)["bev"]
        from fisheye_follow.sim.odometry import relative_pose

        rel = lambda i: torch.tensor([relative_pose(poses[-1], poses[i])], dtype=torch.float32)  # noqa: E731
        vel = len(imgs) - 1 - eng.k_velocity
        ref = net.fuse_and_plan(bev[-1:], [bev[i:i + 1] for i in out.history_ids], [rel(i) for i in out.history_ids],
                                bev[vel:vel + 1], rel(vel))
    np.testing.assert_allclose(out.waypoints, ref["waypoints"][0].numpy(), atol=1e-4)
    np.testing.assert_allclose(out.lead_pose, ref["poses"][0, -1].numpy(), atol=1e-4)


def test_a_velocity_head_on_more_frames_gets_each_of_them_from_the_cache():
    torch.manual_seed(0)
    net = FollowNet(config_from_dict({"model": {**TINY, "velocity_extra_s": [0.2, 0.8]}}).model, default_rig()).eval()
    eng = StreamingEngine(net)
    assert eng.k_velocity_extra == [4, 16] and eng.k_keep == 16
    imgs, poses, spans = [], [], []
    for img, t, pose in frames(24):
        out = eng.step(img, t, pose)
        eng.lead_xy_odom, eng.lead_distance = np.array([pose[0] + 8.0, 0.0]), 8.0
        imgs.append(img)
        poses.append(pose)
        spans.append(out.velocity_frames)
    assert spans == list(range(17)) + [16] * 7  # back to the oldest frame the head reads
    x = torch.from_numpy(np.stack(imgs)).permute(0, 3, 1, 2).float() / 255
    with torch.no_grad():
        bev = net.encode_frame(x)["bev"]
        from fisheye_follow.sim.odometry import relative_pose

        rel = lambda i: torch.tensor([relative_pose(poses[-1], poses[i])], dtype=torch.float32)  # noqa: E731
        last = len(imgs) - 1
        past = [last - k for k in (eng.k_velocity, 4, 16)]
        ref = net.fuse_and_plan(bev[-1:], [bev[i:i + 1] for i in out.history_ids], [rel(i) for i in out.history_ids],
                                bev[past[0]:past[0] + 1], rel(past[0]), None,
                                [bev[i:i + 1] for i in past[1:]], [rel(i) for i in past[1:]])
    assert out.lead_speed_mps == pytest.approx(float(ref["speed"][0]), abs=1e-4)


def test_the_velocity_pair_spans_the_frames_seen_until_the_whole_interval(net):
    eng = StreamingEngine(net)
    spans = [eng.step(img, t, pose).velocity_frames for img, t, pose in frames(eng.k_velocity + 5)]
    assert eng.k_velocity >= 2
    assert spans == list(range(eng.k_velocity)) + [eng.k_velocity] * 5


def test_memory_is_bounded_over_a_long_drive(net):
    eng = StreamingEngine(net)
    sizes = []
    for img, t, pose in frames(300):
        eng.step(img, t, pose)
        eng.lead_xy_odom, eng.lead_distance = np.array([pose[0] + 8.0, 0.0]), 8.0
        sizes.append(len(eng.cache))
    assert max(sizes[150:]) <= max(sizes[:150]) + 2
    assert max(sizes) < 80


def test_camera_and_odometry_faults(net):
    eng = StreamingEngine(net)
    gen = frames(10)
    img, t, pose = next(gen)
    assert eng.step(img, t, pose).waypoints is not None
    black = np.zeros_like(img)
    out = eng.step(black, t + 0.05, pose)
    assert out.waypoints is None and "image black" in out.faults
    out = eng.step(np.full_like(img, 255), t + 0.10, pose)
    assert out.waypoints is None and "image saturated" in out.faults
    out = eng.step(img, t + 0.15, (math.nan, 0.0, 0.0))
    assert out.waypoints is None and "odometry not finite" in out.faults
    ok = eng.step(img, t + 0.20, pose)
    assert ok.waypoints is not None
    dup = eng.step(img, t + 0.20, pose)  # repeated timestamp
    assert dup.waypoints is None and any("not increasing" in f for f in dup.faults)
    late = eng.step(img, t + 0.10, pose)  # from the past
    assert late.waypoints is None
    gap = eng.step(img, t + 1.0, pose)  # dropped frames: still planned, reported
    assert gap.waypoints is not None and any("dropped" in f for f in gap.faults)


def test_agent_never_emits_non_finite_commands(net):
    agent = E2EAgent(net)
    for k, (img, t, pose) in enumerate(frames(30)):
        if k % 5 == 3:
            img = np.zeros_like(img)
        odo = OdometryReading(t, math.nan if k == 7 else 3.0, 0.0, (math.nan, 0, 0) if k == 11 else pose)
        cmd = agent.step(Observation(t, img, odo))
        assert math.isfinite(cmd.accel_mps2) and math.isfinite(cmd.steer_rad)
    assert agent.interventions["fault"] >= 6
