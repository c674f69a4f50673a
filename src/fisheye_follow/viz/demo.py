"""`fisheye-follow demo`: the project's main job.

Drives the shipped end-to-end checkpoint (camera only: images, timestamps, odometry) closed loop in
the simulator on the paper's route and the braking scenario, prints the paper-style tables and
writes the benchmark report: trajectory and error plots, a video per scenario with the mask, the
sampled history frames, the planned waypoints and the BEV features, and ``index.html``.
"""

from __future__ import annotations

from pathlib import Path

DEMO_SCENARIOS = ("route", "brake_3.5")


def run_demo(out_dir, scenarios=DEMO_SCENARIOS, seed_count: int = 1, video_s: float = 30.0, agent: str = "e2e",
             checkpoint=None, backend: str = "torch", onnx_dir=None) -> int:
    """Run ``agent`` (default: e2e on the shipped checkpoint) on ``scenarios``; returns the exit code
    (1 when anything collided)."""
    from ..eval.benchmark import evaluate, make_agent
    from ..model.shipped import shipped_checkpoint

    if agent != "expert" and checkpoint is None:
        checkpoint = shipped_checkpoint()

    def factory():
        return make_agent(agent, checkpoint, backend=backend, onnx_dir=onnx_dir)

    factory()  # fail early on a bad checkpoint
    out = Path(out_dir)
    result = evaluate(factory, list(scenarios), seed_count, out, video_s=video_s)
    lines = ["| scenario | avg long (m) | max long (m) | avg lat (m) | max lat (m) | UJ/km | PBD (m) | collision |",
             "|---|---|---|---|---|---|---|---|"]
    for r in result["runs"]:
        pbd = "-" if r["pbd_m"] is None else f"{r['pbd_m']:.2f}"
        lines.append(f"| {r['scenario']} | {r['avg_long_m']:.2f} | {r['max_long_m']:.2f} | {r['avg_lat_m']:.2f} | "
                     f"{r['max_lat_m']:.2f} | {r['uj_per_km']:.1f} | {pbd} | {r['collision'] or 'none'} |")
    table = "\n".join(lines)
    head = f"# Demo: {result['agent']} closed loop" + (f" ({checkpoint})" if checkpoint else "")
    (out / "results.md").write_text(head + "\n\n" + table + "\n")
    print(table)
    print(f"\nreport: {(out / 'index.html').resolve()} (results.md, tables.md, *_trajectory.png, *_errors.png, "
          "*.mp4)")
    return 0 if all(r["collision"] is None for r in result["runs"]) else 1
