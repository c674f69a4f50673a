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
