"""Pictures of closed-loop runs: trajectories on a 1 m grid and errors over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np

LEAD_COLOUR = "#f2c200"  # yellow, as in the paper's figures
EGO_COLOUR = "#1fa64a"  # green


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path_png) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    path_png = Path(path_png)
    path_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path_png)
    plt.close(fig)
    return path_png


def plot_trajectories(result, path_png, title: str | None = None) -> Path:
    """Top-down paths of the lead (yellow) and the ego (green), equal axes, 1 m grid where it fits."""
    plt = _plt()
    from matplotlib.ticker import MultipleLocator

    s = result.series
    xs = np.concatenate([s["lead_x"], s["ego_x"]])
    ys = np.concatenate([s["lead_y"], s["ego_y"]])
    span = max(xs.max() - xs.min(), ys.max() - ys.min(), 10.0)
    fig, ax = plt.subplots(figsize=(7, 7), dpi=110)
    ax.plot(s["lead_x"], s["lead_y"], color=LEAD_COLOUR, lw=2.2, label="lead")
    ax.plot(s["ego_x"], s["ego_y"], color=EGO_COLOUR, lw=1.2, label="ego")
    ax.plot(s["ego_x"][:1], s["ego_y"][:1], "o", color=EGO_COLOUR)
    ax.set_aspect("equal")
    grid = 1.0 if span <= 120 else 10.0
    ax.xaxis.set_minor_locator(MultipleLocator(grid))
    ax.yaxis.set_minor_locator(MultipleLocator(grid))
    ax.grid(which="minor", color="#cccccc", lw=0.3)
    ax.grid(which="major", color="#999999", lw=0.5)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="best")
    m = result.metrics
    ax.set_title(title or f"{result.agent} on {result.scenario} (seed {result.seed}); grid {grid:g} m\n"
                 f"lat avg/max {m.avg_lat_m:.2f}/{m.max_lat_m:.2f} m, long avg/max {m.avg_long_m:.2f}/"
                 f"{m.max_long_m:.2f} m")
    return _save(fig, path_png)


def plot_time_series(result, path_png) -> Path:
    """Distance driven, speeds, e_long and e_lat over time (the paper's closed-loop figure)."""
    plt = _plt()
    s = result.series
    t = s["t_s"]
    dist_ego = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(s["ego_x"]), np.diff(s["ego_y"])))])
    dist_lead = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(s["lead_x"]), np.diff(s["lead_y"])))])
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), dpi=110, sharex=True)
    axes[0].plot(t, dist_lead, color=LEAD_COLOUR, label="lead")
    axes[0].plot(t, dist_ego, color=EGO_COLOUR, label="ego")
    axes[0].set_ylabel("distance (m)")
    axes[1].plot(t, s["lead_v"], color=LEAD_COLOUR, label="lead")
    axes[1].plot(t, s["ego_v"], color=EGO_COLOUR, label="ego")
    axes[1].set_ylabel("speed (m/s)")
    axes[2].plot(t, s["e_long_m"], color="#c0392b")
    axes[2].set_ylabel("e_long (m)")
    axes[3].plot(t, s["e_lat_m"], color="#2c3e98")
    axes[3].set_ylabel("e_lat (m)")
    axes[3].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.axvspan(0, 3.0, color="#dddddd", alpha=0.5, lw=0)  # the warm-up, not scored
    axes[0].legend(loc="upper left")
    axes[0].set_title(f"{result.agent} on {result.scenario} (seed {result.seed}); grey: 3 s warm-up")
    return _save(fig, path_png)


def trace_series(rows: list[dict]) -> dict[str, np.ndarray]:
    """The arrays ``(T,)`` a supervisor trace (``fisheye-follow trace --out``) is plotted from: time, speeds,
    the ego's actual and commanded acceleration, e_long on the straight gap (m, the truth's gap minus
    d*(v)), and the step indices ``(E,)`` where an uncomfortable jerk event begins (the metric's test,
    the lateral acceleration from the heading's rate)."""
    from ..protocol import DT_S, FOLLOWING_POLICY
    from .metrics import uncomfortable_jerk_starts

    col = lambda k: np.array([float(r[k]) for r in rows], np.float64)  # noqa: E731
    v = col("ego_v_mps")
    yaw = np.unwrap(col("ego_yaw_rad"))
    yaw_rate = np.diff(yaw, prepend=2 * yaw[:1] - yaw[1:2]) / DT_S if len(yaw) > 1 else 0.0 * yaw
    # (the first row's rate is the second's)
    accel = col("ego_accel_mps2")
    return {"t_s": col("t_s"), "ego_v": v, "lead_v": col("lead_v_mps"), "ego_a": accel,
            "command_a": col("accel_mps2"), "e_long_m": col("gap_m") - FOLLOWING_POLICY.desired_gap_m(v),
            "jerk_starts": uncomfortable_jerk_starts(accel, v * yaw_rate)}


def plot_traces(traces: dict[str, list[dict]], path_png, from_s: float | None = None,
                until_s: float | None = None, title: str | None = None) -> Path:
    """Supervisor traces of one scenario side by side (label -> rows): speeds, e_long and the
    acceleration (actual thick, commanded thin) with each uncomfortable jerk event marked, between
    ``from_s`` and ``until_s``; the legend counts each trace's events there and gives its max |e_long|
    (after the metric's warm-up)."""
    from .metrics import WARMUP_S

    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), dpi=110, sharex=True)
    colours = ("#1fa64a", "#c0392b", "#2c3e98", "#8e44ad")
    for n, (label, rows) in enumerate(traces.items()):
        s, c = trace_series(rows), colours[n % len(colours)]
        t = s["t_s"]
        shown = (t >= (-np.inf if from_s is None else from_s)) & (t <= (np.inf if until_s is None else until_s))
        scored = shown & (t >= WARMUP_S)
        starts = s["jerk_starts"][shown[s["jerk_starts"]]]  # (the metric counts them in the warm-up too)
        peak = f": max |e_long| {np.abs(s['e_long_m'][scored]).max():.2f} m" if scored.any() else ""
        if n == 0:
            axes[0].plot(t[shown], s["lead_v"][shown], color=LEAD_COLOUR, lw=2.0, label="lead")
        axes[0].plot(t[shown], s["ego_v"][shown], color=c, lw=1.0, label=label)
        axes[1].plot(t[shown], s["e_long_m"][shown], color=c, lw=1.0, label=label + peak)
        axes[2].plot(t[shown], s["ego_a"][shown], color=c, lw=1.2, label=f"{label}: {len(starts)} jerk events")
        axes[2].plot(t[shown], s["command_a"][shown], color=c, lw=0.5, alpha=0.7)
        axes[2].plot(t[starts], s["ego_a"][starts], "v", color=c, ms=6)
    axes[0].set_ylabel("speed (m/s)")
    axes[1].set_ylabel("e_long (m)")
    axes[2].set_ylabel("acceleration (m/s²)")
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[0].set_title(title or "acceleration: actual (thick), commanded (thin), jerk events (triangles)")
    return _save(fig, path_png)
