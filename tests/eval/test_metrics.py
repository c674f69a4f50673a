"""Metrics on hand-built trajectories with known answers."""

import numpy as np

from fisheye_follow.eval.metrics import (episode_metrics, moving_average, post_braking_distance, tracking_kept,
                                         uncomfortable_jerk_events)

DT = 0.05


def test_avg_and_max_after_warmup():
    t = np.arange(0, 10, DT)
    e_long = np.where(t < 3, 50.0, 0.5)  # the warm-up is excluded
    e_long[t > 9] = -1.5
    e_lat = np.full_like(t, -0.2)
    m = episode_metrics(t, e_long, e_lat, np.full_like(t, 6.0), np.full_like(t, 5.0), np.zeros_like(t),
                        np.zeros_like(t), np.full_like(t, 5.0), None)
    n_total, n_neg = np.sum(t >= 3), np.sum(t > 9)
    assert abs(m.avg_long_m - (0.5 * (n_total - n_neg) + 1.5 * n_neg) / n_total) < 1e-9
    assert m.max_long_m == 1.5 and abs(m.avg_lat_m - 0.2) < 1e-12 and abs(m.max_lat_m - 0.2) < 1e-12
    assert abs(m.distance_km - 0.05) < 1e-9 and m.uj_events == 0 and m.tracking_kept and m.pbd_m is None


def test_jerk_events_counts_maximal_runs():
    t = np.arange(0, 20, DT)
    accel = np.zeros_like(t)
    accel[(t >= 5) & (t < 8)] = 2.0  # two steps of 2 m/s^2: jerk 40 m/s^3 before smoothing
    accel[(t >= 12)] = -3.0
    assert uncomfortable_jerk_events(accel, np.zeros_like(t)) == 3  # up at 5 s, down at 8 s, down at 12 s
    # a slow ramp (1 m/s^3) is comfortable
    ramp = np.clip((t - 5) * 1.0, 0, 2)
    assert uncomfortable_jerk_events(ramp, np.zeros_like(t)) == 0
    # lateral jerk counts too, and simultaneous runs are one event
    assert uncomfortable_jerk_events(accel, accel) == 3


def test_moving_average_keeps_constant_signal():
    x = np.full(50, 3.0)
    np.testing.assert_allclose(moving_average(x, 0.2), x)


def test_pbd_and_tracking():
    gap = np.array([6.0, 5.0, 4.0, 3.2, 3.1, 3.1])
    assert post_braking_distance(gap, [3, 2, 1, 0.5, 0.0, 0.0], [2, 1, 0, 0, 0, 0]) == 3.1
    assert post_braking_distance(gap, [3, 2, 1, 0.5, 0.2, 0.1], [0] * 6) is None
    g = np.full(200, 10.0)
    g[50:90] = 16.0  # 40 steps = 2.0 s above 15 m: still kept
    assert tracking_kept(g, None)
    g[50:91] = 16.0  # 2.05 s: lost
    assert not tracking_kept(g, None)
    assert not tracking_kept(np.full(10, 5.0), "lead")
