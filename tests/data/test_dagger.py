"""DAgger roll-outs: the network drives, the expert labels and takes the wheel near trouble."""

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from fisheye_follow.data.dagger import PolicyDriver, TakeoverConfig, time_to_collision_s
from fisheye_follow.data.generate import GenerateConfig, generate_episode
from fisheye_follow.protocol import FOLLOWING_POLICY
from fisheye_follow.sim.vehicle_dynamics import Command

from conftest import tiny_checkpoint

NET_CMD, EXPERT_CMD = Command(1.0, 0.1), Command(-3.0, 0.0)


@dataclass
class _Obs:
    t_s: float
    privileged: object = "privileged"


class _FakeAgent:
    def __init__(self):
        self.seen = []

    def reset(self):
        self.seen.clear()

    def step(self, obs):
        self.seen.append(obs.privileged)
        return NET_CMD


def _info(gap_m, v_ego=5.0, v_lead=5.0, e_lat=0.0):
    return SimpleNamespace(gap_m=gap_m, e_lat_m=e_lat, ego=SimpleNamespace(v_mps=v_ego),
                           lead=SimpleNamespace(v_mps=v_lead))


def test_time_to_collision():
    assert time_to_collision_s(6.0, 5.0, 3.0) == 3.0
    assert time_to_collision_s(6.0, 3.0, 5.0) == math.inf
    assert time_to_collision_s(6.0, 4.0, 4.0) == math.inf


def test_the_expert_takes_over_near_trouble_and_hands_back_once_settled():
    agent = _FakeAgent()
    driver = PolicyDriver(agent, TakeoverConfig(takeover_gap_m=2.0, takeover_ttc_s=1.2, handback_after_s=2.0))
    good = FOLLOWING_POLICY.desired_gap_m(5.0)
    assert driver.command(_Obs(0.0), _info(good), EXPERT_CMD) == NET_CMD
    assert driver.command(_Obs(0.1), _info(1.9), EXPERT_CMD) == EXPERT_CMD  # gap too short
    # back at the policy's gap, but not for long enough yet: the expert keeps driving
    assert driver.command(_Obs(1.0), _info(good), EXPERT_CMD) == EXPERT_CMD
    assert driver.command(_Obs(2.2), _info(good), EXPERT_CMD) == NET_CMD
    # closing fast at a normal gap: time to collision 6.5 / 6 s < 1.2 s
    assert driver.command(_Obs(3.0), _info(good, v_ego=7.0, v_lead=1.0), EXPERT_CMD) == EXPERT_CMD
    # long enough, at the gap, but still closing: no hand-back
    assert driver.command(_Obs(6.0), _info(good, v_ego=5.5, v_lead=5.0), EXPERT_CMD) == EXPERT_CMD
    assert driver.command(_Obs(6.1), _info(good), EXPERT_CMD) == NET_CMD
    # off the lead's path
    assert driver.command(_Obs(7.0), _info(good, e_lat=1.6), EXPERT_CMD) == EXPERT_CMD
    assert driver.takeovers == 3 and driver.steps_network == 3 and driver.steps_expert == 5
    # the network saw every step (its history is one continuous drive), never the privileged block
    assert agent.seen == [None] * 8


def test_a_dagger_episode_is_driven_by_the_network_and_labelled_by_the_expert(tmp_path):
    ckpt = tiny_checkpoint(tmp_path / "net.pt")
    cfg = GenerateConfig(frames=16, frames_per_episode=16, image_size=(128, 96), seed=5, policy_checkpoint=str(ckpt))
    rec = generate_episode(cfg, 3)
    assert "dagger" in rec.tags and len(rec.t_s) == 16
    by_expert = np.all(np.isclose(rec.command_executed, rec.command_expert), axis=1)
    assert not by_expert.all()  # an untrained network's commands are not the expert's
    # the label is the expert's plan from the state reached: its first waypoint lies ahead of the ego
    # within what one 0.3 s step at the recorded speed covers
    step_m = np.linalg.norm(rec.waypoints_ego[:, 0], axis=1)
    assert np.all(np.abs(step_m - 0.3 * rec.ego_speed_mps) < 0.3 * 3.0 + 0.1)
    # deterministic: resuming a DAgger dataset regenerates nothing differently
    again = generate_episode(cfg, 3)
    assert np.array_equal(rec.command_executed, again.command_executed)
    assert np.array_equal(rec.rgb, again.rgb)
    # the perturbed-expert episode of the same id is another drive
    plain = generate_episode(GenerateConfig(frames=16, frames_per_episode=16, image_size=(128, 96), seed=5), 3)
    assert "dagger" not in plain.tags
    assert not np.array_equal(plain.command_executed, rec.command_executed)


def test_a_window_that_starts_mid_scenario_starts_with_the_expert_driving():
    agent = _FakeAgent()
    driver = PolicyDriver(agent, TakeoverConfig(handback_after_s=2.0))
    driver.reset(expert_first_s=30.0)
    good = FOLLOWING_POLICY.desired_gap_m(5.0)
    assert driver.command(_Obs(30.0), _info(good), EXPERT_CMD) == EXPERT_CMD  # the network's history fills
    assert driver.command(_Obs(31.9), _info(good), EXPERT_CMD) == EXPERT_CMD
    assert driver.command(_Obs(32.0), _info(good), EXPERT_CMD) == NET_CMD
    assert driver.takeovers == 0 and agent.seen == [None] * 3
