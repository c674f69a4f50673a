"""A linear calibration of the network's gap to the lead, fitted on traces of held-out scenarios.

The supervisor reads the network's bumper gap as ``net_gap_offset_m + net_gap_scale * gap`` (see
:class:`~fisheye_follow.agents.e2e.SupervisorConfig`). The fit is a least-squares line of the true gap
on the network's, over the steps of :func:`~fisheye_follow.eval.supervisor_trace.trace_episode` rows
where the two gaps mean the same thing: the lead seen, nearly straight ahead (the metric's gap runs
along the lead's path, the network's on the straight line), and within range.

    fisheye-follow calibrate-gap --scenarios random_90001 random_90002 --out gap_calibration.yaml
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .metrics import WARMUP_S  # the first steps of an episode are left out, as the metrics leave them


@dataclass(frozen=True)
class GapCalibration:
    """``true gap ~ offset_m + scale * network gap`` and how well it fits (m)."""

    scale: float
    offset_m: float
    steps: int  # the trace steps it was fitted on
    raw_mean_abs_m: float  # mean |network gap - true gap| over them
    fitted_mean_abs_m: float  # ... after the calibration

    def supervisor_fields(self) -> dict:
        return {"net_gap_scale": round(self.scale, 4), "net_gap_offset_m": round(self.offset_m, 4)}


def calibration_pairs(rows: list[dict], max_lateral_m: float = 0.5, max_gap_m: float = 12.0
                      ) -> tuple[np.ndarray, np.ndarray]:
    """``(network gap, true gap)`` (m, each ``(K,)``) of the trace rows after the warm-up where the
    lead is seen (mask cells), the network puts it within ``max_lateral_m`` of the car's axis, and
    the true gap is between 1 m and ``max_gap_m``."""
    net, true = [], []
    for r in rows:
        g, n = r["gap_m"], r["net_gap_m"]
        if (r["t_s"] < WARMUP_S or r["mask_cells"] <= 0 or n is None or not np.isfinite(n)
                or abs(r["net_y_m"]) > max_lateral_m or not 1.0 < g < max_gap_m):
            continue
        net.append(n)
        true.append(g)
    return np.asarray(net, float), np.asarray(true, float)


def fit_gap_calibration(net_gap_m: np.ndarray, true_gap_m: np.ndarray) -> GapCalibration:
    """The least-squares line ``true ~ offset + scale * net`` over ``(K,)`` pairs (K >= 2, two
    distinct network gaps at least)."""
    from ..errors import FisheyeFollowError

    if len(net_gap_m) < 2 or np.ptp(net_gap_m) <= 0:
        raise FisheyeFollowError(f"gap calibration: {len(net_gap_m)} usable steps with distinct network gaps; "
                                 "run longer or more scenarios")
    a = np.stack([np.ones_like(net_gap_m), net_gap_m], axis=1)
    (offset, scale), *_ = np.linalg.lstsq(a, true_gap_m, rcond=None)
    fitted = offset + scale * net_gap_m
    return GapCalibration(scale=float(scale), offset_m=float(offset), steps=len(net_gap_m),
                          raw_mean_abs_m=float(np.mean(np.abs(net_gap_m - true_gap_m))),
                          fitted_mean_abs_m=float(np.mean(np.abs(fitted - true_gap_m))))


def calibration_yaml(cal: GapCalibration, sources: list[str]) -> str:
    """A supervisor config (``--supervisor-config``) that sets the calibration, with how it was made."""
    lines = [f"# The network's gap calibrated on {cal.steps} trace steps of {', '.join(sources)}",
             "# (fisheye-follow calibrate-gap): mean |network gap - true gap| "
             f"{cal.raw_mean_abs_m:.3f} m as read, {cal.fitted_mean_abs_m:.3f} m calibrated."]
    lines += [f"{k}: {v}" for k, v in cal.supervisor_fields().items()]
    return "\n".join(lines) + "\n"
