"""The ``fisheye-follow`` command: one CLI, one subcommand per job.

User errors (a malformed file, a missing scenario) are printed as one line without a traceback and
exit with status 2.
"""

from __future__ import annotations

import argparse
import functools
import math
import sys
from pathlib import Path

from .errors import FisheyeFollowError


def _cmd_camera(args) -> int:
    from .camera import CameraMount, FisheyeRig, default_rig, read_calib_results
    from .camera.ground_grid import write_ground_grid

    rig = default_rig()
    if args.calib_file is not None:
        max_inc = None if args.max_incidence_deg is None else math.radians(args.max_incidence_deg)
        cam = read_calib_results(args.calib_file, max_inc)
        m = args.mount
        mount = rig.mount if m is None else CameraMount(m[0], m[1], m[2], *map(math.radians, m[3:]))
        rig = FisheyeRig(cam, mount)
    cam = rig.camera
    fov = cam.fov_deg()
    cu, cv = cam.centre_uv
    mt = rig.mount
    lines = [
        f"image size        : {cam.width} x {cam.height} px",
        f"distortion centre : u={cu:.2f} v={cv:.2f} px (OCam row xc={cam.xc:.2f}, column yc={cam.yc:.2f})",
        f"field of view     : horizontal {fov['horizontal']:.2f} deg, vertical {fov['vertical']:.2f} deg, "
        f"lens circle {fov['lens_circle']:.2f} deg",
        f"polynomials       : pol degree {len(cam.pol) - 1}, invpol degree {len(cam.invpol) - 1}",
        f"mount             : x={mt.x_m:.2f} y={mt.y_m:.2f} z={mt.z_m:.2f} m, roll={math.degrees(mt.roll_rad):.1f} "
        f"pitch={math.degrees(mt.pitch_rad):.1f} yaw={math.degrees(mt.yaw_rad):.1f} deg",
    ]
    print("\n".join(lines))
    out = write_ground_grid(rig, args.out, [f"HFOV {fov['horizontal']:.1f} deg, 1 m ground grid",
                                            "red: rear axle x=0, green: centre line y=0"])
    print(f"ground grid picture: {out}")
    return 0


def _cmd_render(args) -> int:
    from .viz.scenario_preview import render_scenario

    summary = render_scenario(args.scenario, args.seed, args.out, strip_frames=args.strip_frames,
                              video_s=args.video_s, duration_s=args.duration_s,
                              image_size=tuple(args.size) if args.size else _default_size())
    print(f"{summary['scenario']} seed {summary['seed']}: {summary['steps']} steps, {summary['t_s']:.1f} s, "
          f"collision: {summary['collision']}")
    for k, v in summary["files"].items():
        print(f"{k:8s}: {v}")
    return 0


def _default_size():
    from .camera.default import DEFAULT_IMAGE_SIZE

    return DEFAULT_IMAGE_SIZE


def _cmd_generate(args) -> int:
    from .data.generate import GenerateConfig, generate_dataset

    try:
        i, n = (int(x) for x in args.shard.split("/"))
    except ValueError:
        raise FisheyeFollowError(f"--shard must look like I/N (e.g. 0/4), got {args.shard!r}") from None
    cfg = GenerateConfig(frames=args.frames, frames_per_episode=args.frames_per_episode, seed=args.seed,
                         image_size=tuple(args.size) if args.size else _default_size(),
                         first_episode=args.first_episode, gap_offset_std_m=args.gap_offset_std,
                         gap_offset_mean_m=args.gap_offset_mean,
                         quiet_gap_m=args.quiet_gap, test_fraction=args.test_fraction,
                         policy_checkpoint=str(args.policy_checkpoint or ""), policy_onnx_dir=str(args.policy_onnx or ""),
                         stop_window_s=args.stop_window, require_tag=args.require_tag,
                         start_delay_max_s=args.start_delay)
    if cfg.policy_checkpoint and not Path(cfg.policy_checkpoint).is_file():
        raise FisheyeFollowError(f"--policy-checkpoint {cfg.policy_checkpoint}: no such file")
    from .data.episode_store import link_episodes

    for src in args.include:
        try:
            linked, present = link_episodes(src, args.out)
        except (FileNotFoundError, FileExistsError) as e:
            raise FisheyeFollowError(f"--include: {e}") from None
        print(f"included {src}: {linked} episodes linked, {present} already there")
    summary = generate_dataset(args.out, cfg, workers=args.workers, shard=(i, n))
    print(f"generated {summary['episodes_generated']} episodes ({summary['frames_generated']} frames) in "
          f"{summary['wall_s']:.0f} s = {summary['frames_per_s']:.1f} frames/s; "
          f"{summary['episodes_done_before']} were already done; {summary['episodes_total']} episodes in {args.out}")
    return 0


def _cmd_dataset(args) -> int:
    if args.action == "check":
        from .data.check import check_dataset

        report = check_dataset(args.dir)
        print(report.format())
        return 0 if report.ok else 1
    from .data.show import dataset_summary, write_sample_sheet

    summary = dataset_summary(args.dir)
    import json

    print(json.dumps(summary, indent=2, default=str))
    out = write_sample_sheet(args.dir, args.out)
    print(f"sample sheet: {out}")
    return 0


def _cmd_train(args) -> int:
    import json

    from .model.config import load_config
    from .model.curves import plot_curves
    from .model.open_loop import open_loop_metrics
    from .model.train import train
    from .model.train_data import ClipTrainingSet

    cfg = load_config(args.config)
    test_set = None

    def eval_fn(net, step):
        nonlocal test_set
        if test_set is None:
            test_set = ClipTrainingSet(args.data, cfg, "test", seed=cfg.train.seed, stride=cfg.train.clip_current * 4)
        m = open_loop_metrics(net, test_set, cfg, device=next(net.parameters()).device, max_items=args.eval_clips)
        with (Path(args.out) / "open_loop.jsonl").open("a") as f:
            f.write(json.dumps({"step": step, **m}) + "\n")
        return m["all"]

    res = train(cfg, args.data, args.out, resume=args.resume, eval_fn=eval_fn)
    curves = plot_curves(args.out)
    print(f"trained to step {res['step']}: loss {res.get('loss', float('nan')):.4f}; run in {args.out}; "
          f"curves: {curves}")
    return 0


def _cmd_train_planner(args) -> int:
    import json

    from .agents.planner import train_planner

    m = train_planner(args.data, args.out, steps=args.steps, draws=args.draws, seed=args.seed)
    print(json.dumps(m, indent=2))
    print(f"planner: {args.out}")
    return 0


#: the agents that run a network (the multi-stage baseline: its perception network)
NETWORK_AGENTS = ("e2e", "no-mask", "fixed-interval", "single-frame", "multi-stage")


def _onnx_dir(args, agent: str):
    """The export directory for ``--backend onnxruntime`` (exported once here, into a temporary
    directory when ``--onnx`` is not given), None for the PyTorch backend."""
    if args.backend == "torch":
        return None
    if agent not in NETWORK_AGENTS:
        raise FisheyeFollowError(f"--backend {args.backend} runs the network of an agent; agent {agent!r} has none")
    from .eval.benchmark import agent_checkpoint

    checkpoint = agent_checkpoint(agent, args.checkpoint)
    if checkpoint is None:
        raise FisheyeFollowError(f"--backend {args.backend} needs --checkpoint")
    from .runtime.export import ensure_onnx

    d = ensure_onnx(checkpoint, args.onnx)
    print(f"onnxruntime backend: {d}")
    return d


def _supervisor(args):
    """The network agents' supervisor, as :func:`~fisheye_follow.agents.e2e.supervisor_config` takes
    it: the checkpoint's own settings (True), off with ``--no-supervisor``, or the fields of
    ``--supervisor-config FILE`` over the checkpoint's settings (a note on stderr names those the file
    leaves as they are), or over the defaults with ``--supervisor-base defaults``."""
    from .agents.e2e import checkpoint_supervisor, load_supervisor_config, read_supervisor_fields, supervisor_changes
    from .eval.benchmark import agent_checkpoint

    if args.supervisor_config is not None and args.no_supervisor:
        raise FisheyeFollowError("--supervisor-config and --no-supervisor contradict each other: pick one")
    if args.supervisor_config is None:
        return not args.no_supervisor
    if args.supervisor_base == "defaults":
        return load_supervisor_config(args.supervisor_config)
    fields = read_supervisor_fields(args.supervisor_config)
    ckpt = agent_checkpoint(args.agent, args.checkpoint)
    if ckpt is not None and Path(ckpt).is_file():
        kept = {k: v for k, v in supervisor_changes(checkpoint_supervisor(ckpt)).items() if k not in fields}
        if kept:  # (a settings file measured on another release would silently run with these too)
            print(f"supervisor: {args.supervisor_config} leaves {len(kept)} of the settings {ckpt} was released "
                  f"with as they are: {kept}; --supervisor-base defaults takes its fields over the defaults",
                  file=sys.stderr)
    return fields


def _checkpoint_label(args) -> str:
    """``--checkpoint`` as results record it: its path, or ``shipped`` for the default network."""
    return str(args.checkpoint) if args.checkpoint else "shipped"


def _cmd_evaluate(args) -> int:
    from .agents.e2e import supervisor_changes
    from .eval.benchmark import SUITES, evaluate, make_agent

    if args.suite not in SUITES:
        raise FisheyeFollowError(f"unknown suite {args.suite!r}; known: {sorted(SUITES)}")
    if args.workers < 1:
        raise FisheyeFollowError(f"--workers must be at least 1, got {args.workers}")
    scenarios = args.scenarios or SUITES[args.suite]
    _set_threads(args)
    onnx_dir = _onnx_dir(args, args.agent)
    sup = _supervisor(args)
    probe = make_agent(args.agent, args.checkpoint, sup, args.backend, onnx_dir)  # fail early on a bad agent
    identity = {"agent": args.agent, "checkpoint": _checkpoint_label(args),
                "supervisor": not args.no_supervisor, "backend": args.backend}
    sup = getattr(probe, "sup", None)  # as resolved (the checkpoint's own settings): once, not per episode
    changes = supervisor_changes(sup) if sup is not None and sup.enabled else {}
    if changes:  # runs with the default supervisor keep their old identity
        identity["supervisor_config"] = changes
    result = evaluate(functools.partial(make_agent, args.agent, args.checkpoint, sup, args.backend, onnx_dir),
                      scenarios, args.seeds, args.out, video_s=args.video_s, identity=identity, resume=args.resume,
                      workers=args.workers, worker_threads=args.threads or 1)
    print((Path(args.out) / "tables.md").read_text())
    print(f"results: {Path(args.out) / 'results.json'}")
    return 0 if all(r["collision"] is None for r in result["runs"]) else 1


def _cmd_trace(args) -> int:
    import json

    from .eval.benchmark import make_agent
    from .eval.supervisor_trace import format_trace, trace_episode

    _set_threads(args)
    label = args.supervisor_config.stem if args.supervisor_config else (
        "no supervisor" if args.no_supervisor else "the checkpoint's settings")
    traces = {label: None}  # (this run's rows go first)
    for path in args.beside:  # read first: a bad file fails before the episode runs
        try:
            stored = json.loads(path.read_text())
            name = stored.get("supervisor", path.stem)
            traces[name if name not in traces else f"{name} ({path.stem})"] = stored["rows"]
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as e:
            raise FisheyeFollowError(f"{path}: not a trace written by `fisheye-follow trace --out` ({e})") from e
        if stored.get("scenario") != args.scenario or stored.get("seed") != args.seed:
            raise FisheyeFollowError(f"{path}: a trace of {stored.get('scenario')} seed {stored.get('seed')}, "
                                     f"not of {args.scenario} seed {args.seed}")
    if args.beside and args.plot is None:
        raise FisheyeFollowError("--beside draws stored traces beside this one: give --plot PNG too")
    agent = make_agent(args.agent, args.checkpoint, _supervisor(args), args.backend, _onnx_dir(args, args.agent))
    rows = trace_episode(agent, args.scenario, args.seed, args.until)
    print(format_trace(rows, args.from_s, args.every))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"agent": args.agent, "scenario": args.scenario, "seed": args.seed,
                                        "checkpoint": _checkpoint_label(args), "supervisor": label,
                                        "rows": rows}, default=float))
        print(f"trace: {args.out} ({len(rows)} steps)")
    if args.plot:
        from .eval.plots import plot_traces

        traces[label] = rows
        plot_traces(traces, args.plot, args.from_s or None, args.until,
                    title=f"{args.agent} on {args.scenario} (seed {args.seed}); acceleration: actual (thick), "
                          "commanded (thin), jerk events (triangles)")
        print(f"plot: {args.plot}")
    return 0


def _cmd_calibrate_gap(args) -> int:
    import numpy as np
    from tqdm import tqdm

    from .eval.benchmark import make_agent
    from .eval.gap_calibration import calibration_pairs, calibration_yaml, fit_gap_calibration
    from .eval.supervisor_trace import trace_episode

    _set_threads(args)
    agent = make_agent(args.agent, args.checkpoint, _supervisor(args), args.backend, _onnx_dir(args, args.agent))
    pairs = []
    for name in tqdm(args.scenarios, unit="episode", desc="calibrate-gap"):
        pairs.append(calibration_pairs(trace_episode(agent, name, args.seed)))
    cal = fit_gap_calibration(*(np.concatenate(p) for p in zip(*pairs)))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(calibration_yaml(cal, [f"{n} (seed {args.seed})" for n in args.scenarios]))
    print(f"gap calibration: true gap = {cal.offset_m:+.3f} m + {cal.scale:.4f} x network gap over {cal.steps} steps; "
          f"mean |error| {cal.raw_mean_abs_m:.3f} m as read, {cal.fitted_mean_abs_m:.3f} m calibrated")
    print(f"supervisor config: {args.out}")
    return 0


def _cmd_open_loop(args) -> int:
    import json

    from .model.config import config_from_dict
    from .model.open_loop import format_open_loop_table, open_loop_metrics
    from .model.train import load_checkpoint
    from .model.train_data import ClipTrainingSet

    _set_threads(args)
    net, ckpt = load_checkpoint(args.checkpoint)
    cfg = config_from_dict(ckpt["config"], str(args.checkpoint))
    data = ClipTrainingSet(args.data, cfg, args.split, seed=cfg.train.seed, stride=cfg.train.clip_current * 4)
    m = open_loop_metrics(net, data, cfg, max_items=args.clips)
    print(format_open_loop_table(m))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"checkpoint": str(args.checkpoint), "data": str(args.data),
                                        "split": args.split, **m}, indent=2))
        print(f"metrics: {args.out}")
    return 0


def _cmd_release(args) -> int:
    from .agents.e2e import load_supervisor_config, supervisor_changes
    from .model.train import release_weights

    sup = {} if args.supervisor_config is None else supervisor_changes(load_supervisor_config(args.supervisor_config))
    out = release_weights(args.checkpoint, args.out, supervisor=sup)
    print(f"{out}: {out.stat().st_size / 2**20:.1f} MiB (fp16 weights, config, step"
          + (f"; supervisor {sup})" if sup else ")"))
    return 0


def _cmd_fit_velocity_head(args) -> int:
    from .model.velocity_head_fit import fit_velocity_head, report_table

    for d in args.data:
        if not Path(d).is_dir():
            raise FisheyeFollowError(f"{d}: dataset directory not found")
    _set_threads(args)
    report = fit_velocity_head(args.checkpoint, args.data, args.extra_s, args.out, epochs=args.epochs, seed=args.seed)
    print(report_table(report))
    print(f"\nwrote {args.out} (the test split: {report['episodes']['test']} episodes, "
          f"{report['frames']['test']} frames)")
    return 0


def _cmd_fit_pose_head(args) -> int:
    from .model.mask_blob import LIFT_BLOB_MODES
    from .model.pose_head_fit import fit_pose_head, report_table

    if args.lift_blob is not None and args.lift_blob not in LIFT_BLOB_MODES:
        raise FisheyeFollowError(f"--lift-blob must be one of {', '.join(LIFT_BLOB_MODES)}, got {args.lift_blob!r}")
    for d in args.data:
        if not Path(d).is_dir():
            raise FisheyeFollowError(f"{d}: dataset directory not found")
    _set_threads(args)
    report = fit_pose_head(args.checkpoint, args.data, args.out, epochs=args.epochs, seed=args.seed,
                           lift_blob=args.lift_blob, lr=args.lr, cache_dir=args.cache, history=args.history)
    print(report_table(report))
    print(f"\nwrote {args.out} (the test split: {report['episodes']['test']} episodes, "
          f"{report['test']['new']['frames']} frames with the lead in view)")
    return 0


def _cmd_compare(args) -> int:
    from .eval.report import compare_runs

    md, page = compare_runs(args.runs, args.out)
    print(md)
    print(f"report: {page}")
    return 0


def _cmd_demo(args) -> int:
    from .viz.demo import run_demo

    from .model.shipped import shipped_checkpoint

    _demo_backend(args)
    _set_threads(args)
    if args.agent == "expert":
        if args.backend != "torch":
            raise FisheyeFollowError(f"demo --backend {args.backend}: the expert has no network")
        return run_demo(args.out, agent="expert")
    if args.checkpoint is None:
        args.checkpoint = shipped_checkpoint()
    return run_demo(args.out, agent=args.agent, checkpoint=args.checkpoint, backend=args.backend,
                    onnx_dir=_onnx_dir(args, args.agent))


def _demo_backend(args) -> None:
    """Resolve the demo's ``--backend auto``: PyTorch for an agent without a network (the expert, the
    rule-based agent) and where onnxruntime is not installed, else onnxruntime; onnxruntime on one
    intra-op thread unless ``--threads`` is given. The whole demo took 9 min 39 s that way on a 2-core
    AMD EPYC, against 11 min 29 s on PyTorch (one thread per core) and 13 min 59 s on onnxruntime with two
    threads, which contend with the simulator's renderer and the video for the cores (BENCHMARKS.md,
    "A second CPU")."""
    if args.backend == "auto":
        if args.agent not in NETWORK_AGENTS:
            args.backend = "torch"
        else:
            from .runtime.export import _require_onnx

            try:
                _require_onnx()  # onnxruntime, and onnx for the export the backend starts with
                args.backend = "onnxruntime"
            except FisheyeFollowError:
                print("demo: onnx/onnxruntime is not installed (pip install -e '.[export]'); the network runs on "
                      "PyTorch")
                args.backend = "torch"
    if args.backend == "onnxruntime" and args.threads is None:
        args.threads = 1


def _cmd_export(args) -> int:
    from .runtime.export import export_onnx, parity_table

    if not args.checkpoint.exists():
        raise FisheyeFollowError(f"{args.checkpoint}: checkpoint not found")
    report = export_onnx(args.checkpoint, args.out, n_frames=args.frames, scenario=args.scenario,
                         opset=args.opset)
    print(parity_table(report))
    print(f"\nwrote {args.out / 'frame_encoder.onnx'}, {args.out / 'fusion_planner.onnx'}, {args.out / 'export.json'}")
    if not report["ok"]:
        print("ONNX and PyTorch differ beyond the tolerance", file=sys.stderr)
        return 1
    return 0


def _add_backend_args(p, auto: bool = False) -> None:
    choices, backend_help = ["torch", "onnxruntime"], "run the network on PyTorch or on onnxruntime (the ONNX export)"
    if auto:  # the demo's default, resolved by _demo_backend
        choices = ["auto", *choices]
        backend_help += "; auto: onnxruntime when it is installed, on one thread unless --threads says otherwise"
    p.add_argument("--backend", choices=choices, default=choices[0], help=backend_help)
    p.add_argument("--onnx", type=Path, default=None,
                   help="export directory for --backend onnxruntime (exported there when empty; default: a "
                        "temporary one)")
    p.add_argument("--threads", type=int, default=None,
                   help="CPU threads of PyTorch and onnxruntime (default: one per core); give 1 to each of several runs that share "
                        "the cores: oversubscribed threads made a step 20x slower here")


def _add_supervisor_args(p) -> None:
    p.add_argument("--no-supervisor", action="store_true", help="e2e agents without the safety supervisor")
    p.add_argument("--supervisor-config", type=Path, default=None, metavar="FILE",
                   help="YAML of SupervisorConfig fields that replace the checkpoint's own settings (the defaults, "
                        "unless the checkpoint was released with others; configs/supervisor/)")
    p.add_argument("--supervisor-base", choices=("checkpoint", "defaults"), default="checkpoint",
                   help="what --supervisor-config's fields replace: the checkpoint's own settings (default) or "
                        "the defaults (a file's settings alone, e.g. one measured on an earlier release)")


def _set_threads(args) -> None:
    if getattr(args, "threads", None) is not None:
        if args.threads < 1:
            raise FisheyeFollowError(f"--threads must be at least 1, got {args.threads}")
        import torch

        torch.set_num_threads(args.threads)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fisheye-follow", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("camera", help="describe a calibration and draw the projected 1 m ground grid")
    p.add_argument("calib_file", nargs="?", type=Path, help="OCamCalib calib_results.txt (default: the shipped sensor)")
    p.add_argument("--max-incidence-deg", type=float, default=None,
                   help="edge of the lens circle (default: where the polynomial stops being monotonic)")
    p.add_argument("--mount", type=float, nargs=6, metavar=("X", "Y", "Z", "ROLL", "PITCH", "YAW"),
                   help="mount in metres and degrees (default: the shipped mount)")
    p.add_argument("--out", type=Path, default=Path("out/camera_ground_grid.png"), help="picture to write")
    p.set_defaults(func=_cmd_camera)

    p = sub.add_parser("render", help="drive a scenario with the expert; write frames, depth, mask, top-down map, video")
    p.add_argument("--scenario", required=True, help="a scenario name of the suite (see docs/scenarios.md)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--strip-frames", type=int, default=6)
    p.add_argument("--video-s", type=float, default=20.0, help="seconds of video from the start")
    p.add_argument("--duration-s", type=float, default=None, help="stop after this many seconds")
    p.add_argument("--size", type=int, nargs=2, metavar=("W", "H"), default=None, help="image size")
    p.set_defaults(func=_cmd_render)

    p = sub.add_parser("generate", help="generate the behaviour-cloning dataset (resumable, shardable)")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--frames", type=int, default=30_000, help="frames in the whole dataset (all shards)")
    p.add_argument("--frames-per-episode", type=int, default=150)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--shard", default="0/1", help="I/N: generate the episodes i with i %% N == I")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--size", type=int, nargs=2, metavar=("W", "H"), default=None, help="image size")
    p.add_argument("--first-episode", type=int, default=0, help="the first episode id (to add episodes to a dataset)")
    p.add_argument("--gap-offset-std", type=float, default=0.0,
                   help="gap DART: std (m) of the slow gap offset the perturbed expert holds; 0: off")
    p.add_argument("--gap-offset-mean", type=float, default=0.0,
                   help="far-gap DART: the mean (m) that offset reverts to, e.g. 9 to hold the lead 10-20 m ahead")
    p.add_argument("--quiet-gap", type=float, default=3.0, help="no perturbation below this gap (m)")
    p.add_argument("--test-fraction", type=float, default=0.1333,
                   help="share of episodes in the test split (0: all train, e.g. DAgger data added to a dataset)")
    p.add_argument("--policy-checkpoint", type=Path, default=None,
                   help="DAgger: this network drives (without the supervisor), the expert labels and takes over")
    p.add_argument("--policy-onnx", type=Path, default=None,
                   help="DAgger: run the network on onnxruntime from (or exporting to) this directory")
    p.add_argument("--stop-window", type=float, default=0.0, metavar="S",
                   help="record from S seconds before the lead's first stop (the expert drives unrecorded until "
                        "then); 0: from the start")
    p.add_argument("--require-tag", default="", metavar="TAG",
                   help="only scenarios with this tag (e.g. junction_stop: the lead stops at an intersection, "
                        "then turns); other draws are skipped")
    p.add_argument("--start-delay", type=float, default=0.0, metavar="S",
                   help="late-start DART: when the lead moves off, the standing expert waits up to S seconds "
                        "(uniform) before it follows; 0: off")
    p.add_argument("--include", type=Path, nargs="+", default=[], metavar="DIR",
                   help="first link every episode of these datasets into --out (symlinks, no copy)")
    p.set_defaults(func=_cmd_generate)

    p = sub.add_parser("dataset", help="check a dataset, or show its statistics and sample frames")
    p.add_argument("action", choices=["check", "show"])
    p.add_argument("dir", type=Path)
    p.add_argument("--out", type=Path, default=Path("out/dataset_samples.png"), help="picture (show)")
    p.set_defaults(func=_cmd_dataset)

    p = sub.add_parser("train", help="train the network (configs/*.yaml) on a generated dataset")
    p.add_argument("--config", type=Path, required=True)
    p.add_argument("--data", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint")
    p.add_argument("--eval-clips", type=int, default=40, help="test clips of each open-loop evaluation")
    p.set_defaults(func=_cmd_train)

    p = sub.add_parser("train-planner", help="train the multi-stage baseline's planner (explicit lead state in, "
                                             "waypoints out) on a dataset's labels")
    p.add_argument("--data", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True, help="the planner file (.pt) to write")
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--draws", type=int, default=3, help="simulated perception-noise sequences per episode")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_cmd_train_planner)

    p = sub.add_parser("evaluate", help="closed-loop benchmark of an agent on a scenario suite")
    p.add_argument("--agent", required=True,
                   help="expert, expert-plan, rule-based, e2e, no-mask, fixed-interval, single-frame")
    p.add_argument("--checkpoint", type=Path, default=None)
    p.add_argument("--suite", default="paper")
    p.add_argument("--scenarios", nargs="*", default=None, help="a subset of the suite's scenarios")
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--out", type=Path, required=True)
    _add_supervisor_args(p)
    p.add_argument("--video-s", type=float, default=20.0, help="seconds of video per scenario (seed 0); 0: none")
    p.add_argument("--resume", action="store_true",
                   help="skip the episodes already in --out/runs for the same agent, checkpoint and options")
    p.add_argument("--workers", type=int, default=1,
                   help="run the episodes in this many processes at once, each on --threads threads (default 1); "
                        "the same runs as one process, only the response times move with the load")
    _add_backend_args(p)
    p.set_defaults(func=_cmd_evaluate)

    p = sub.add_parser("trace", help="a network agent's supervisor step by step through one scenario, beside "
                                     "the simulator's truth")
    p.add_argument("--agent", choices=NETWORK_AGENTS, default="e2e")
    p.add_argument("--checkpoint", type=Path, default=None, help="default: the shipped network")
    p.add_argument("--scenario", required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--until", type=float, default=None, metavar="T", help="stop at T s (default: the episode's end)")
    p.add_argument("--from", dest="from_s", type=float, default=0.0, metavar="T", help="print from T s on")
    p.add_argument("--every", type=float, default=0.5, help="print a row every this many s (0: every step); "
                   "steps braking harder than 2.5 m/s^2 are always printed")
    p.add_argument("--out", type=Path, default=None, help="write every step here (JSON)")
    p.add_argument("--plot", type=Path, default=None, metavar="PNG",
                   help="draw speeds, e_long and the acceleration with its jerk events, from --from to --until")
    p.add_argument("--beside", type=Path, nargs="+", default=[], metavar="JSON",
                   help="with --plot: traces of the same scenario and seed (--out files) drawn beside this one")
    _add_supervisor_args(p)
    _add_backend_args(p)
    p.set_defaults(func=_cmd_trace)

    p = sub.add_parser("calibrate-gap", help="fit the supervisor's calibration of the network's gap on held-out "
                                             "scenarios (a supervisor config to pass with --supervisor-config)")
    p.add_argument("--agent", choices=NETWORK_AGENTS, default="e2e")
    p.add_argument("--checkpoint", type=Path, default=None, help="default: the shipped network")
    p.add_argument("--scenarios", nargs="+", default=[f"random_{s}" for s in range(90001, 90007)],
                   help="scenarios it drives (default: six random training scenarios that no generated episode draws)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, required=True, help="the supervisor config (YAML) to write")
    _add_supervisor_args(p)
    _add_backend_args(p)
    p.set_defaults(func=_cmd_calibrate_gap)

    p = sub.add_parser("open-loop", help="a checkpoint's open-loop errors on a dataset split, overall, per gap "
                                         "range and per scenario tag")
    p.add_argument("--checkpoint", type=Path, required=True)
    p.add_argument("--data", type=Path, required=True, help="a dataset directory (fisheye-follow generate --out)")
    p.add_argument("--split", choices=["train", "test"], default="test")
    p.add_argument("--clips", type=int, default=None, help="at most this many clips (default: all)")
    p.add_argument("--out", type=Path, default=None, help="also write the metrics to this JSON file")
    p.add_argument("--threads", type=int, default=None, help="PyTorch's CPU threads")
    p.set_defaults(func=_cmd_open_loop)

    p = sub.add_parser("release", help="a checkpoint's weights as fp16 without optimiser state (the shipped file)")
    p.add_argument("--checkpoint", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--supervisor-config", type=Path, default=None, metavar="FILE",
                   help="YAML of SupervisorConfig fields the network was measured with: recorded in the file, "
                        "agents built on it use them (configs/supervisor/)")
    p.set_defaults(func=_cmd_release)

    p = sub.add_parser("fit-velocity-head", help="a network whose velocity head reads more past frames, the head "
                                                 "fitted on the frozen network's frame embeddings")
    p.add_argument("--checkpoint", type=Path, required=True, help="the network (its other weights are kept)")
    p.add_argument("--data", type=Path, nargs="+", required=True, help="datasets: train split fits, test split scores")
    p.add_argument("--extra-s", type=float, nargs="+", required=True, metavar="S",
                   help="the past frames (s before the current one) the head reads besides the network's interval")
    p.add_argument("--out", type=Path, required=True, help="the new checkpoint")
    p.add_argument("--epochs", type=int, default=60)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=None, help="CPU threads of PyTorch (default: one per core)")
    p.set_defaults(func=_cmd_fit_velocity_head)

    p = sub.add_parser("fit-pose-head", help="a network whose lead-pose head is refitted on the frozen network's "
                                             "fused features (its other weights kept)")
    p.add_argument("--checkpoint", type=Path, required=True, help="the network (its other weights are kept)")
    p.add_argument("--data", type=Path, nargs="+", required=True, help="datasets: train split fits, test split scores")
    p.add_argument("--out", type=Path, required=True, help="the new checkpoint")
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--lr", type=float, default=3e-4,
                   help="AdamW's learning rate (cosine schedule), starting from the trained head")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--lift-blob", default=None, metavar="MODE",
                   help="the blob filter while encoding: all, largest or tracked (default: the one the checkpoint "
                        "was released with)")
    p.add_argument("--history", default="engine", metavar="SOURCE",
                   help="the history frames: picked by the streaming engine on the network's own estimates, as in "
                        "closed loop (default), or by the sampler on the noisy labels, as in training")
    p.add_argument("--cache", type=Path, default=None, metavar="DIR",
                   help="keep each episode's GRU states here: a second fit of the same network reads them")
    p.add_argument("--threads", type=int, default=None, help="CPU threads of PyTorch (default: one per core)")
    p.set_defaults(func=_cmd_fit_pose_head)

    p = sub.add_parser("compare", help="several benchmark runs (evaluate --out DIRs) in one table and page")
    p.add_argument("runs", nargs="+", type=Path, help="directories written by `fisheye-follow evaluate`")
    p.add_argument("--out", type=Path, default=Path("out/compare"))
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser("demo", help="the main job: closed-loop following in the simulator, with a report")
    p.add_argument("--out", type=Path, default=Path("out/demo"))
    p.add_argument("--agent", default="e2e", help="e2e (default) or any evaluate agent, e.g. expert")
    p.add_argument("--checkpoint", type=Path, default=None, help="default: the checkpoint shipped in the package")
    _add_backend_args(p, auto=True)
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser("export", help="export the network to ONNX and check it against PyTorch")
    p.add_argument("--checkpoint", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True, help="directory for the .onnx files and export.json")
    p.add_argument("--frames", type=int, default=12, help="simulator frames to record the check inputs on")
    p.add_argument("--scenario", default="route", help="the scenario those frames come from")
    p.add_argument("--opset", type=int, default=17, help="ONNX opset (16 or later: grid_sample)")
    p.set_defaults(func=_cmd_export)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except FisheyeFollowError as exc:
        print(f"fisheye-follow {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
