"""The noise on the labelled lead positions the training sampler reads."""

import numpy as np

from fisheye_follow.model.config import Config
from fisheye_follow.model.train_data import noisy_lead_xy_odom
from fisheye_follow.sampling import make_sampler, sample_episode


def _drive(n=600, dt=0.05, speed=5.0, gap=8.0):
    """The ego and the lead at 5 m/s, the lead 8 m ahead, along the x axis."""
    x = np.arange(n) * speed * dt
    return {"odom_pose": np.stack([x, np.zeros(n), np.zeros(n)], 1),
            "lead_pose_ego": np.tile([gap, 0.0, 0.0], (n, 1))}


def test_fresh_noise_is_as_before_and_correlated_noise_drifts_with_the_same_spread():
    v = _drive()
    xy, dist = noisy_lead_xy_odom(v, 0.2, np.random.default_rng(0))
    ref = v["lead_pose_ego"][:, :2] + np.random.default_rng(0).normal(0.0, 1.0, (600, 2)) * (0.2 + 0.03 * 8.0)
    np.testing.assert_allclose(xy, v["odom_pose"][:, :2] + ref, atol=1e-9)
    np.testing.assert_allclose(dist, np.linalg.norm(ref, axis=1))
    for corr_s, lag1 in ((0.0, (-0.15, 0.15)), (2.0, (0.95, 1.0))):
        noise = noisy_lead_xy_odom(v, 0.2, np.random.default_rng(1), corr_s, 0.05)[0] - v["odom_pose"][:, :2] \
            - v["lead_pose_ego"][:, :2]
        r = np.corrcoef(noise[1:, 0], noise[:-1, 0])[0, 1]
        assert lag1[0] < r < lag1[1], (corr_s, r)
        assert 0.5 * 0.44 < noise[:, 0].std() < 1.5 * 0.44, (corr_s, noise[:, 0].std())  # std 0.2 + 3 % of 8 m


def test_correlated_noise_gives_the_sampler_a_history_as_old_as_without_noise():
    """Fresh noise each frame adds to the distance the lead seems to travel, so the sampler picks a younger
    history than on the true positions (the engine's case, on the network's smooth estimates)."""
    m = Config().model
    v = _drive()

    def age(xy, dist):
        h = np.array([s.frame_ids for s in sample_episode(make_sampler(m.sampler, m.n_history, m.sampler_sigma_m),
                                                          xy, dist)])
        return float((np.arange(len(h))[:, None] - h)[100:].mean())

    truth = age(v["odom_pose"][:, :2] + v["lead_pose_ego"][:, :2], np.linalg.norm(v["lead_pose_ego"][:, :2], axis=1))
    fresh = age(*noisy_lead_xy_odom(v, 0.2, np.random.default_rng(0)))
    drifting = age(*noisy_lead_xy_odom(v, 0.2, np.random.default_rng(0), 2.0, 0.05))
    assert fresh < 0.7 * truth and abs(drifting - truth) < abs(fresh - truth) / 2, (fresh, drifting, truth)
