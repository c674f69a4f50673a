"""Counterfactual ego-speed labels: the expert's roll-out re-run at another speed, placed on the label path."""

import numpy as np

from fisheye_follow.agents.expert import plan_distances_m
from fisheye_follow.model.speed_augment import augment_speeds, place_along_label, replan_for_speed
from fisheye_follow.model.train_data import ClipTrainingSet
from fisheye_follow.protocol import FOLLOWING_POLICY, WAYPOINT_DT_S


def _arc(wps):
    return np.cumsum(np.linalg.norm(np.diff(np.vstack([[0.0, 0.0], wps]), axis=0), axis=1))


def _quarter_circle_label(dists, radius=15.0):
    phi = np.asarray(dists) / radius
    return np.stack([radius * np.sin(phi), radius * (1 - np.cos(phi))], 1)


def test_placing_the_same_distances_returns_the_label_and_longer_ones_continue_straight():
    d = np.linspace(1.0, 10.0, 10)
    wps = _quarter_circle_label(d)
    np.testing.assert_allclose(place_along_label(wps, d, d), wps, atol=1e-12)
    out = place_along_label(wps, d, d + 2.0)
    # beyond the last waypoint: straight on along the last segment, 2 m further
    tail = (wps[-1] - wps[-2]) / np.linalg.norm(wps[-1] - wps[-2])
    np.testing.assert_allclose(out[-1], wps[-1] + 2.0 * tail, atol=1e-9)
    # inside: on the circle (chords are a hair inside it)
    r = np.linalg.norm(out[:-2] - [0.0, 15.0], axis=1)
    assert np.all(np.abs(r - 15.0) < 0.02)


def test_a_standing_label_has_no_direction_and_uses_the_ego_axis():
    out = place_along_label(np.zeros((10, 2)), np.zeros(10), np.linspace(0.1, 1.0, 10))
    np.testing.assert_allclose(out, np.stack([np.linspace(0.1, 1.0, 10), np.zeros(10)], 1))


def test_a_slower_counterfactual_ego_catches_up_and_a_faster_one_falls_back():
    v_lead, v = 5.0, 5.0
    gap = FOLLOWING_POLICY.desired_gap_m(v)
    d = plan_distances_m(gap, v, 0.0, v_lead, 0.0)
    np.testing.assert_allclose(np.diff(np.concatenate([[0.0], d])) / WAYPOINT_DT_S, v, atol=1e-6)  # steady
    wps = np.stack([d, np.zeros_like(d)], 1)
    np.testing.assert_allclose(replan_for_speed(wps, gap, v, 0.0, v_lead, 0.0, 0.0), wps, atol=1e-5)
    for dv in (-1.5, 1.5):
        new = replan_for_speed(wps, gap, v, 0.0, v_lead, 0.0, dv)
        speeds = np.diff(np.concatenate([[0.0], new[:, 0]])) / WAYPOINT_DT_S
        assert np.sign(speeds[0] - v) == np.sign(dv)  # it starts at its own speed ...
        # ... and accelerates (or brakes) towards the lead's: the plan depends on the speed difference
        assert abs(speeds[-1] - v_lead) < 0.6 * abs(speeds[0] - v_lead)
        assert np.sign(speeds[-1] - speeds[0]) == -np.sign(dv)


def test_augment_speeds_offsets_the_input_and_replans_only_the_drawn_samples():
    d = plan_distances_m(6.0, 4.0, 0.0, 4.5, 0.0)
    wps = np.stack([d, np.zeros_like(d)], 1)
    vec = {"ego_speed_mps": np.full(4, 4.0), "gap_m": np.full(4, 6.0), "command_expert": np.zeros((4, 2)),
           "lead_speed_mps": np.full(4, 4.5), "lead_accel_mps2": np.zeros(4)}
    odom = np.full(4, 4.1, np.float32)
    labels = np.repeat(wps[None].astype(np.float32), 4, 0)
    same = augment_speeds(vec, [0, 1, 2, 3], odom, labels, 1.0, 0.0, np.random.default_rng(0))
    np.testing.assert_array_equal(same[0], odom)
    np.testing.assert_array_equal(same[1], labels)
    s1, w1 = augment_speeds(vec, [0, 1, 2, 3], odom, labels, 1.0, 1.0, np.random.default_rng(5))
    s2, w2 = augment_speeds(vec, [0, 1, 2, 3], odom, labels, 1.0, 1.0, np.random.default_rng(5))
    np.testing.assert_array_equal(s1, s2)  # seeded
    np.testing.assert_array_equal(w1, w2)
    assert np.all(s1 != odom) and np.all(s1 >= 0)
    for i in range(4):  # each label is the plan for the offset speed (the odometry's noise kept)
        dv = float(s1[i] - odom[i])
        np.testing.assert_allclose(_arc(w1[i]), plan_distances_m(6.0, 4.0 + dv, 0.0, 4.5, 0.0), atol=1e-4)


def test_only_the_training_split_is_augmented(tiny_dataset, tiny_config):
    cfg = tiny_config(speed_augment_std_mps=1.0, speed_augment_prob=1.0)
    plain, aug = ClipTrainingSet(tiny_dataset, tiny_config(), "train"), ClipTrainingSet(tiny_dataset, cfg, "train")
    a, b = plain[0], aug[0]
    assert not np.allclose(a["ego_motion"][:, 0], b["ego_motion"][:, 0])
    np.testing.assert_array_equal(a["ego_motion"][:, 1], b["ego_motion"][:, 1])  # yaw rate untouched
    assert not np.allclose(a["waypoints"], b["waypoints"])
    np.testing.assert_array_equal(aug[0]["waypoints"], b["waypoints"])  # the same clip, the same offsets
    t_plain, t_aug = ClipTrainingSet(tiny_dataset, tiny_config(), "test"), ClipTrainingSet(tiny_dataset, cfg, "test")
    np.testing.assert_array_equal(t_plain[0]["waypoints"], t_aug[0]["waypoints"])
