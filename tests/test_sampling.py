"""Dynamic spatial sampling (Algorithm 1) and its alternatives, on hand-made lead motions."""

import numpy as np
import pytest

from fisheye_follow.sampling import (DynamicSpatialSampler, FixedIntervalSampler, SingleFrameSampler, make_sampler,
                                     sample_episode)

DT = 0.05


def straight(speeds):
    """Lead positions (T, 2) on the x axis for per-frame speeds (m/s)."""
    x = np.concatenate([[0.0], np.cumsum(np.asarray(speeds[1:]) * DT)])
    return np.stack([x, np.zeros_like(x)], 1)


def test_constant_speed_picks_evenly_spaced_frames_along_the_lead_path():
    xy = straight(np.full(400, 5.0))  # 0.25 m per frame
    d = 10.0
    hist = sample_episode(DynamicSpatialSampler(3, 1.0), xy, np.full(400, d))
    k = 399
    h = hist[k]
    assert h.n_distinct == 3 and list(h.frame_ids) == sorted(h.frame_ids) and max(h.frame_ids) < k
    behind = xy[k, 0] - xy[list(h.frame_ids), 0]
    np.testing.assert_allclose(behind, [7.5, 5.0, 2.5], atol=0.6)  # i * D / (N + 1), oldest first


def test_queue_span_never_exceeds_the_lead_distance():
    xy = straight(np.full(300, 4.0))
    s = DynamicSpatialSampler(3, 0.5)
    for k in range(300):
        s.update(k, xy[k], 6.0)
        assert s.lead_s - s.queue[0].lead_s <= 6.0 + 1e-9
    assert len(s.queue) <= 6.0 / 0.5 + 1


def test_stationary_lead_keeps_the_history_of_where_it_came_from():
    speeds = np.concatenate([np.full(200, 4.0), np.zeros(400)])  # drives 10 s, then stands 20 s
    xy = straight(speeds)
    dyn = sample_episode(DynamicSpatialSampler(3, 1.0), xy, np.full(len(xy), 8.0))
    fixed = sample_episode(FixedIntervalSampler(3, 10), xy, np.full(len(xy), 8.0))
    k = len(xy) - 1
    # dynamic: still three distinct frames showing the lead 2, 4, 6 m back along its path
    assert dyn[k].n_distinct == 3
    np.testing.assert_allclose(xy[k, 0] - xy[list(dyn[k].frame_ids), 0], [6.0, 4.0, 2.0], atol=0.6)
    assert dyn[k] == dyn[k - 300]  # nothing changes while it stands
    # fixed interval: its frames all show the lead at the same place
    assert np.ptp(xy[list(fixed[k].frame_ids), 0]) == 0.0


def test_lead_closer_than_sigma_and_short_history():
    xy = straight(np.full(100, 3.0))
    h = sample_episode(DynamicSpatialSampler(3, 2.0), xy, np.full(100, 1.5))
    assert all(len(x.frame_ids) == 3 for x in h)
    assert all(x.n_distinct == 1 for x in h[1:])  # only one queued frame fits in 1.5 m
    first = DynamicSpatialSampler(3, 1.0).update(0, (0.0, 0.0), 10.0)
    assert first.frame_ids == (0, 0, 0) and first.n_distinct == 0  # the current frame stands in
    s = DynamicSpatialSampler(3, 1.0)
    for k in range(6):  # 1.5 m travelled: 2 queued frames
        out = s.update(k, (0.3 * k, 0.0), 10.0)
    assert len(out.frame_ids) == 3 and out.n_distinct == 2 and list(out.frame_ids) == sorted(out.frame_ids)


def test_reversing_and_nan_are_handled():
    x = np.concatenate([np.linspace(0, 10, 100), np.linspace(10, 7, 60)])
    xy = np.stack([x, np.zeros_like(x)], 1)
    xy[50] = np.nan
    h = sample_episode(DynamicSpatialSampler(3, 1.0), xy, np.full(len(x), 6.0))
    for k, x_h in enumerate(h):
        assert all(i <= k for i in x_h.frame_ids) and list(x_h.frame_ids) == sorted(x_h.frame_ids)


def test_fixed_and_single_and_factory():
    f = FixedIntervalSampler(3, 5)
    out = [f.update(k) for k in range(30)]
    assert out[29].frame_ids == (14, 19, 24) and out[2].frame_ids == (0, 0, 0)
    assert SingleFrameSampler().update(5).frame_ids == ()
    assert isinstance(make_sampler("dynamic"), DynamicSpatialSampler)
    with pytest.raises(ValueError, match="unknown sampler"):
        make_sampler("random")
