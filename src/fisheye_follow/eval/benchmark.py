"""`fisheye-follow evaluate`: every scenario of a suite for K seeds, metrics and paper-style tables.

Each metric is averaged over seeds (EVALUATION.md). Tables follow the paper's layout:
Table I (route following errors), Table II (lateral accuracy per scenario), Table III (braking:
RT, UJ/km, max e_long, PBD), then sudden acceleration and the challenging scenarios.
"""

from __future__ import annotations

import hashlib
import json
import platform
from pathlib import Path

import numpy as np

from ..sim.scenario import SUITE_PAPER
from .closed_loop import run_episode
from .plots import plot_time_series, plot_trajectories

SUITES = {"paper": list(SUITE_PAPER)}
LATERAL = ("roundabout", "right_angle", "u_turn")
BRAKING = ("brake_3.5", "brake_5")
ACCEL = ("accel_10_20", "accel_0_20")
WEATHER = ("route", "route_dusk", "route_night", "route_rain")
# what the network of each ablation agent must have been trained with (the name goes into the tables)
ABLATION_MODELS = {"no-mask": {"use_mask": False}, "fixed-interval": {"sampler": "fixed"},
                   "single-frame": {"sampler": "single"}}


def agent_checkpoint(name: str, checkpoint=None):
    """``checkpoint``, or for the agents whose network defaults to the shipped one (e2e, and
    multi-stage, whose perception stage is its lead pose and speed heads) the shipped file."""
    if checkpoint is None and name in ("e2e", "multi-stage"):
        from ..model.shipped import shipped_checkpoint

        return shipped_checkpoint()
    return checkpoint


def make_agent(name: str, checkpoint=None, supervisor=True, backend: str = "torch", onnx_dir=None,
               planner=None):
    """An agent by name; the e2e agents run their network on ``backend`` (torch or onnxruntime), with
    ``supervisor`` as :func:`~fisheye_follow.agents.e2e.supervisor_config` takes it (``True``: the
    checkpoint's own settings)."""
    from ..agents.expert import ExpertAgent, ExpertPlanFollower
    from ..errors import FisheyeFollowError

    if name == "expert":
        return ExpertAgent()
    if name == "expert-plan":
        return ExpertPlanFollower()
    if name == "rule-based":
        from ..agents.rule_based import RuleBasedAgent

        return RuleBasedAgent()
    checkpoint = agent_checkpoint(name, checkpoint)
    if name == "e2e" or name in ABLATION_MODELS:
        if checkpoint is None:
            raise FisheyeFollowError(f"agent {name} needs --checkpoint (its own trained network)")
        from ..agents.e2e import load_e2e_agent

        agent = load_e2e_agent(checkpoint, name=name, supervisor=supervisor, backend=backend, onnx_dir=onnx_dir)
        _check_ablation(name, agent.engine.cfg, checkpoint)
        return agent
    if name == "multi-stage":  # checkpoint: the perception network; the planner: the shipped one by default
        from ..agents.multi_stage import load_multi_stage_agent

        return load_multi_stage_agent(checkpoint, planner, name=name, supervisor=supervisor, backend=backend,
                                      onnx_dir=onnx_dir)
    raise FisheyeFollowError(f"unknown agent {name!r}; known: expert, expert-plan, rule-based, e2e, no-mask, "
                             "fixed-interval, single-frame, multi-stage")


def _check_ablation(name: str, model_cfg, checkpoint) -> None:
    """Refuse to label a network with an ablation it was not trained as (or the reverse)."""
    from ..errors import FisheyeFollowError

    want = ABLATION_MODELS.get(name, {"use_mask": True, "sampler": "dynamic"})
    got = {k: getattr(model_cfg, k) for k in want}
    if got != want:
        raise FisheyeFollowError(f"agent {name}: checkpoint {checkpoint} was trained with {got}, "
                                 f"agent {name} needs {want}; pick the agent that matches it")


def evaluate(agent_factory, scenarios, seeds: int, out_dir, progress: bool = True, plots: bool = True,
             video_s: float = 20.0, identity: dict | None = None, resume: bool = False, workers: int = 1,
             worker_threads: int = 1) -> dict:
    """Run ``agent_factory()`` on every scenario and seed; write results.json, tables.md, the
    pictures and videos of seed 0 (``video_s`` seconds each; 0 for none) and index.html.

    Each finished episode is also kept as ``runs/<scenario>_seed<k>_<identity hash>.json`` (written
    atomically) with the agent's ``identity`` (agent name, checkpoint, supervisor, backend; default:
    the name of the first agent built; ``resume`` needs it given). ``resume`` skips the
    episodes already there with the same identity, so a killed evaluation continues where it
    stopped; and the tables gather every run file of that identity in the directory, so several
    processes can share one suite (each with its own ``scenarios``) and the last one to finish
    writes the whole table.

    ``workers`` > 1 runs the episodes in that many processes at once (spawned; each builds a fresh
    agent per episode, as one process does, on ``worker_threads`` PyTorch and onnxruntime threads), so
    ``agent_factory`` must pickle (a class, or a ``functools.partial`` of :func:`make_agent`) and the
    ``identity`` be given. Every episode is the same run as in one process: only the response times
    differ, with the load.
    """
    from tqdm import tqdm

    from .report import write_report

    out = Path(out_dir)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    if resume and not identity:
        raise ValueError("resume needs the agent's identity (which runs in the directory are its own)")
    if workers > 1 and not identity:
        raise ValueError("workers need the agent's identity (the run files they write are named by it)")
    ident = dict(identity or {})  # without one: the name of the first agent built
    agent_name = ident.get("agent")
    with tqdm(total=len(scenarios) * seeds, unit="episode", desc="evaluate", disable=not progress) as bar:
        todo = []
        for name in scenarios:
            for seed in range(seeds):
                run_file = _run_file(out, name, seed, ident)
                if resume and run_file.is_file() and json.loads(run_file.read_text()).get("identity") == ident:
                    bar.update(1)
                else:
                    todo.append((name, seed))
        if workers > 1 and len(todo) > 1:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor, as_completed

            with ProcessPoolExecutor(min(workers, len(todo)), mp_context=mp.get_context("spawn"),
                                     initializer=_init_worker, initargs=(worker_threads,)) as pool:
                jobs = [pool.submit(_run_one, agent_factory, out, name, seed, ident, plots, video_s)
                        for name, seed in todo]
                try:
                    for job in as_completed(jobs):
                        agent_name = job.result()[0]
                        bar.update(1)
                except BaseException:  # a failed episode: the ones not started are not run
                    for job in jobs:
                        job.cancel()
                    raise
        else:
            for name, seed in todo:
                agent_name, ident = _run_one(agent_factory, out, name, seed, ident, plots, video_s)
                bar.update(1)
    runs = _gather_runs(out, ident)
    summary = summarise(runs)
    agent_name = agent_name or ident.get("agent")
    result = {"agent": agent_name, "identity": ident, "seeds": max([r["seed"] for r in runs], default=-1) + 1,
              "machine": platform.processor() or platform.machine(), "runs": runs, "mean_over_seeds": summary}
    _write_atomic(out / "results.json", json.dumps(result, indent=2, default=float))
    _write_atomic(out / "tables.md", tables_markdown({agent_name: summary}))
    if plots:
        write_report(out)
    return result


def _init_worker(threads: int) -> None:
    """A spawned evaluation worker: PyTorch's threads (onnxruntime's follow them, see ``OrtBackend``)."""
    import torch

    torch.set_num_threads(threads)


def _run_one(agent_factory, out: Path, name: str, seed: int, ident: dict, plots: bool,
             video_s: float) -> tuple[str, dict]:
    """One episode with a fresh agent: its run file (and seed 0's pictures and video) under ``out``;
    returns the agent's name and the identity it was filed under (``ident``, or the agent's name
    when that is empty)."""
    from ..viz.episode_video import EpisodeVideo

    agent = agent_factory()
    ident = ident or {"agent": agent.name}
    video = None
    if plots and seed == 0 and video_s > 0:
        video = EpisodeVideo(out / f"{name}.mp4", agent, max_s=video_s)
    res = run_episode(agent, name, seed, render=True if video else None, frame_callback=video, progress=False)
    if video:
        video.close()
    entry = {"scenario": name, "seed": seed, **res.metrics.as_dict(),
             "rt_median_ms": float(np.median(res.response_time_s) * 1e3),
             "rt_p99_ms": float(np.percentile(res.response_time_s, 99) * 1e3)}
    if hasattr(agent, "interventions"):
        entry["supervisor"] = dict(agent.interventions)
    _write_atomic(_run_file(out, name, seed, ident), json.dumps({**entry, "identity": ident}, indent=2, default=float))
    if plots and seed == 0:
        plot_trajectories(res, out / f"{name}_trajectory.png")
        plot_time_series(res, out / f"{name}_errors.png")
    return agent.name, ident


def _run_file(out: Path, scenario: str, seed: int, ident: dict) -> Path:
    key = hashlib.sha1(json.dumps(ident, sort_keys=True).encode()).hexdigest()[:8]
    return out / "runs" / f"{scenario}_seed{seed}_{key}.json"


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def _gather_runs(out: Path, ident: dict) -> list[dict]:
    """Every run file under ``out/runs`` of this identity, in suite order then seed."""
    order = {n: i for i, n in enumerate(SUITE_PAPER)}
    runs = []
    for f in (out / "runs").glob("*.json"):
        d = json.loads(f.read_text())
        if d.pop("identity", None) == ident:
            runs.append(d)
    return sorted(runs, key=lambda r: (order.get(r["scenario"], len(order)), r["scenario"], r["seed"]))


def summarise(runs: list[dict]) -> dict:
    """Mean of each numeric metric over seeds, per scenario; collisions counted."""
    by = {}
    for r in runs:
        by.setdefault(r["scenario"], []).append(r)
    out = {}
    for name, rs in by.items():
        keys = [k for k, v in rs[0].items() if isinstance(v, (int, float)) and not isinstance(v, bool) and k != "seed"]
        s = {k: float(np.mean([r[k] for r in rs if r.get(k) is not None])) if any(r.get(k) is not None for r in rs)
             else None for k in keys}
        s["pbd_m"] = float(np.mean([r["pbd_m"] for r in rs if r["pbd_m"] is not None])) \
            if any(r["pbd_m"] is not None for r in rs) else None
        s["collisions"] = sum(r["collision"] is not None for r in rs)
        s["tracking_kept"] = sum(bool(r["tracking_kept"]) for r in rs) / len(rs)
        s["seeds"] = len(rs)
        out[name] = s
    return out


def _f(v, nd=2):
    return "-" if v is None else f"{v:.{nd}f}"


def _collisions_cell(r: dict) -> str:
    """``collisions / runs`` of one scenario's summary (how many seeds each mean is over)."""
    return f"{r['collisions']} / {r['seeds']}" if "seeds" in r else str(r["collisions"])


def tables_markdown(summaries: dict[str, dict]) -> str:
    """Paper-style tables for one or more agents (``{agent: summarise(...)}``)."""
    lines = ["## Table I: following errors on the route (m)", "",
             "| agent | avg long | max long | avg lat | max lat | UJ/km | collisions / runs |", "|---|---|---|---|---|---|---|"]
    for a, s in summaries.items():
        r = s.get("route")
        if r:
            lines.append(f"| {a} | {_f(r['avg_long_m'])} | {_f(r['max_long_m'])} | {_f(r['avg_lat_m'])} | "
                         f"{_f(r['max_lat_m'])} | {_f(r['uj_per_km'], 1)} | {_collisions_cell(r)} |")
    lines += ["", "## Table II: lateral accuracy (avg / max e_lat, m)", "",
              "| agent | " + " | ".join(LATERAL) + " |", "|---|" + "---|" * len(LATERAL)]
    for a, s in summaries.items():
        cells = [f"{_f(s[n]['avg_lat_m'])} / {_f(s[n]['max_lat_m'])}" if n in s else "-" for n in LATERAL]
        lines.append(f"| {a} | " + " | ".join(cells) + " |")
    lines += ["", "## Table III: braking", "",
              "| agent | scenario | RT median / p99 (ms) | UJ/km | max e_long (m) | PBD (m) | collisions / runs |",
              "|---|---|---|---|---|---|---|"]
    for a, s in summaries.items():
        for n in BRAKING:
            if n in s:
                r = s[n]
                lines.append(f"| {a} | {n} | {_f(r['rt_median_ms'], 1)} / {_f(r['rt_p99_ms'], 1)} | "
                             f"{_f(r['uj_per_km'], 1)} | {_f(r['max_long_m'])} | {_f(r['pbd_m'])} | {_collisions_cell(r)} |")
    lines += ["", "## Sudden acceleration", "", "| agent | scenario | max e_long (m) | tracking kept |", "|---|---|---|---|"]
    for a, s in summaries.items():
        for n in ACCEL:
            if n in s:
                lines.append(f"| {a} | {n} | {_f(s[n]['max_long_m'])} | {s[n]['tracking_kept']:.0%} |")
    lines += ["", "## Weather and challenging scenarios", "",
              "| agent | scenario | avg long | max long | avg lat | max lat | collisions / runs | tracking kept |",
              "|---|---|---|---|---|---|---|---|"]
    for a, s in summaries.items():
        for n in WEATHER[1:] + ("narrow", "dense"):
            if n in s:
                r = s[n]
                lines.append(f"| {a} | {n} | {_f(r['avg_long_m'])} | {_f(r['max_long_m'])} | {_f(r['avg_lat_m'])} | "
                             f"{_f(r['max_lat_m'])} | {_collisions_cell(r)} | {r['tracking_kept']:.0%} |")
    return "\n".join(lines) + "\n"
