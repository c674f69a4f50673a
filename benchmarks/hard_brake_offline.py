"""Where the supervisor's hard-brake test would fire, replayed offline on stored traces.

The test (``SupervisorConfig.lead_hard_brake_mps2`` with ``lead_hard_brake_closing_mps``) fires when
the network's lead speed falls faster than a threshold on its line over ``lead_brake_window_s`` while
the network's gap shrinks faster than a closing speed on its line over ``range_rate_window_s``. A
trace (``fisheye-follow trace --out``) records both estimates every step, so the test can be
replayed for other thresholds without driving again. What it cannot show: the runs would part after
the first step where the test's answer changes (the car brakes, and the estimates that follow are
of another run), so each count is of the recorded run's steps. With ``--loom`` the test also fires,
for each growth given, where ``lead_loom_per_s`` would: the speed line below ``-lead_brake_mps2``
(the shipped settings' 2 m/s^2 unless ``--lead-brake`` says) while the slope of ln(mask cells) on a
line over the same window is above the growth (1/s); the closing gate applies to both.

    .venv/bin/python benchmarks/hard_brake_offline.py out/s31_trace_R_brake_5_0.json \\
        out/s32_trace_route0.json --thresholds 2.25 2.5 3.0 --closing 0.5 1.0

prints, per pair (per triple with ``--loom``), each trace's number of firing steps and the first
firing time (s).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from fisheye_follow.agents.e2e import SupervisorConfig, _windowed_rate


def lines(rows: list[dict], speed_window_s: float, gap_window_s: float
          ) -> list[tuple[float, float | None, float | None, float | None]]:
    """``(t_s, lead speed line (m/s^2), network gap line (m/s), mask growth (1/s))`` per trace row,
    fitted as the agent fits them (None while a window is less than half full or the row has no
    estimate; the growth, on the speed's window, keeps its last value through a row without cells)."""
    speeds: list = []
    gaps: list = []
    cells: list = []
    out = []
    growth = None
    for r in rows:
        la = gr = None
        if r["net_speed_mps"] is not None:
            speeds, la = _windowed_rate(speeds, r["t_s"], max(float(r["net_speed_mps"]), 0.0), speed_window_s)
        if r["net_gap_m"] is not None:
            gaps, gr = _windowed_rate(gaps, r["t_s"], float(r["net_gap_m"]), gap_window_s)
        if r["mask_cells"] > 0:
            cells, growth = _windowed_rate(cells, r["t_s"], math.log(r["mask_cells"]), speed_window_s)
        out.append((r["t_s"], la, gr, growth))
    return out


def firing(series, threshold_mps2: float, closing_mps: float, loom_per_s: float | None = None,
           lead_brake_mps2: float = 2.0) -> list[float]:
    """Times (s) at which the test fires on ``series`` from :func:`lines`: the speed line below
    ``-threshold_mps2``, or with ``loom_per_s`` below ``-lead_brake_mps2`` while the mask grows faster
    than that, and the gap line below ``-closing_mps``."""
    def hard(la, growth):
        return la < -threshold_mps2 or (loom_per_s is not None and growth is not None
                                        and la < -lead_brake_mps2 and growth > loom_per_s)
    return [t for t, la, gr, growth in series
            if la is not None and gr is not None and hard(la, growth) and gr < -closing_mps]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("traces", nargs="+", type=Path)
    p.add_argument("--thresholds", nargs="+", type=float, default=[2.0, 2.25, 2.5, 3.0])
    p.add_argument("--closing", nargs="+", type=float, default=[0.5, 1.0, 1.5])
    p.add_argument("--loom", nargs="+", type=float, default=[], help="mask growths (1/s) for lead_loom_per_s")
    p.add_argument("--lead-brake", type=float, default=2.0, help="lead_brake_mps2 (m/s^2; the shipped settings')")
    args = p.parse_args(argv)
    sup = SupervisorConfig()
    series = {path.stem: lines(json.loads(path.read_text())["rows"], sup.lead_brake_window_s, sup.range_rate_window_s)
              for path in args.traces}
    print("| threshold (m/s²) | closing (m/s) | mask growth (1/s) | " + " | ".join(series) + " |")
    print("|---|---|---|" + "---|" * len(series))
    for thr in args.thresholds:
        for cl in args.closing:
            for loom in [None, *args.loom]:
                cells = []
                for s in series.values():
                    times = firing(s, thr, cl, loom, args.lead_brake)
                    cells.append(f"{len(times)} ({times[0]:.2f} s)" if times else "0")
                print(f"| {thr:g} | {cl:g} | {'-' if loom is None else f'{loom:g}'} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
