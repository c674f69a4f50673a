"""An int8 frame encoder on onnxruntime: what static quantization gains on this CPU, and what it changes.

The encoder graph of ``fisheye-follow export`` (backbone, fusion convolutions, depth and mask heads,
masked pooling) is quantized statically (QDQ, int8 weights per channel, uint8 activations, MinMax
calibration on frames the expert drove in random scenarios that no dataset draws) in two ways:

- every convolution;
- only the wide convolutions at the feature stride (the multi-scale fusion and the mask head's first
  layer: WIDE_CONVS), which onnxruntime's profile puts at a quarter of the encoder's time.

Each graph then encodes frames of suite scenarios (rendered while the expert drives, every
``--every``-th step), interleaved with the float32 graph in alternating order on one intra-op thread:
latency medians and p99, the lead mask's kept cells that differ, and the BEV's L1 difference. With
``--profile`` the float32 graph's time per operator type and its slowest nodes (onnxruntime's
profiler) are printed too.

    .venv/bin/python benchmarks/int8_encoder.py [--checkpoint C] [--onnx DIR] [--every 25] [--profile]

Nothing here changes the agents: they run the float32 export.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

CALIBRATION = ("random_93001:0", "random_93002:0", "random_93003:0", "random_93004:0", "random_93005:0",
               "random_93006:0")
EVALUATION = ("route:0", "roundabout:1", "route_dusk:0", "brake_5:0", "narrow:2")
WIDE_CONVS = ("/backbone/fuse/", "/mask_head/mask_head.0/")  # name prefixes of the wide convolutions


def expert_frames(specs, every: int, size_wh) -> np.ndarray:
    """``(N, 3, h, w)`` float32 network inputs of every ``every``-th frame of the expert's drives."""
    from fisheye_follow.agents.expert import ExpertAgent
    from fisheye_follow.eval.closed_loop import run_episode
    from fisheye_follow.model.image_input import network_input

    frames, step = [], [0]

    def keep(sim, obs, info):
        step[0] += 1
        if step[0] % every == 0 and obs.image is not None:
            frames.append(network_input(obs.image, size_wh).numpy()[0])

    for spec in specs:
        scenario, seed = spec.rsplit(":", 1)
        run_episode(ExpertAgent(), scenario, int(seed), render=True, frame_callback=keep)
    return np.stack(frames).astype(np.float32)


def quantized(encoder: Path, out: Path, frames: np.ndarray, only_wide: bool) -> list[str]:
    """Write the int8 encoder to ``out``; returns the names of the convolutions quantized."""
    import onnx
    from onnxruntime.quantization import (CalibrationDataReader, CalibrationMethod, QuantFormat, QuantType,
                                          quantize_static)
    from onnxruntime.quantization.shape_inference import quant_pre_process

    pre = out.with_suffix(".pre.onnx")
    quant_pre_process(str(encoder), str(pre), skip_symbolic_shape=True)
    convs = [n.name for n in onnx.load(str(pre)).graph.node if n.op_type == "Conv"]
    chosen = [n for n in convs if n.startswith(WIDE_CONVS)] if only_wide else convs

    class Frames(CalibrationDataReader):
        def __init__(self):
            self.it = iter({"image": frames[i:i + 1]} for i in range(len(frames)))

        def get_next(self):
            return next(self.it, None)

    quantize_static(str(pre), str(out), Frames(), quant_format=QuantFormat.QDQ, per_channel=True,
                    activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8, op_types_to_quantize=["Conv"],
                    calibrate_method=CalibrationMethod.MinMax, nodes_to_quantize=chosen)
    pre.unlink()
    return chosen


def session(path: Path, profile: bool = False):
    import onnxruntime as ort

    so = ort.SessionOptions()
    so.intra_op_num_threads, so.inter_op_num_threads, so.log_severity_level = 1, 1, 3
    so.enable_profiling = profile
    return ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])


def compare(reference: Path, candidate: Path, frames: np.ndarray) -> dict:
    """Interleaved latency (ms) and the outputs' differences over ``frames``."""
    a, b = session(reference), session(candidate)
    times, cells, differing, rel = ([], []), ([], []), [], []
    for i in range(len(frames)):
        feed = {"image": frames[i:i + 1]}
        res = [None, None]
        for j in ((0, 1) if i % 2 == 0 else (1, 0)):
            t0 = time.perf_counter()
            res[j] = (a, b)[j].run(None, feed)
            times[j].append(time.perf_counter() - t0)
        (bev_a, _, keep_a, *_), (bev_b, _, keep_b, *_) = res
        for j, k in enumerate((keep_a, keep_b)):
            cells[j].append(int(k.sum()))
        differing.append(int((keep_a != keep_b).sum()))
        rel.append(float(np.abs(bev_a - bev_b).sum() / max(np.abs(bev_a).sum(), 1e-9)))
    ms = [np.array(t[5:]) * 1e3 for t in times]  # (the first runs warm the sessions up)
    return {"fp32_median_ms": float(np.median(ms[0])), "fp32_p99_ms": float(np.percentile(ms[0], 99)),
            "int8_median_ms": float(np.median(ms[1])), "int8_p99_ms": float(np.percentile(ms[1], 99)),
            "ratio": float(np.median(ms[1]) / np.median(ms[0])), "cells_fp32": float(np.mean(cells[0])),
            "cells_int8": float(np.mean(cells[1])), "cells_differing_mean": float(np.mean(differing)),
            "cells_differing_max": int(np.max(differing)),
            "frames_with_a_differing_cell": int(np.sum(np.array(differing) > 0)),
            "bev_l1_relative_median": float(np.median(rel)), "bev_l1_relative_max": float(np.max(rel))}


def profile(encoder: Path, frames: np.ndarray, runs: int = 60) -> tuple[list, list]:
    """Mean ms per run of each operator type and of each node, largest first (onnxruntime's profiler)."""
    s = session(encoder, profile=True)
    for i in range(runs):
        s.run(None, {"image": frames[i % len(frames):i % len(frames) + 1]})
    trace = s.end_profiling()
    by_op, by_node = collections.defaultdict(float), collections.defaultdict(float)
    for e in json.loads(Path(trace).read_text()):
        if e.get("cat") == "Node" and e["name"].endswith("_kernel_time"):
            by_op[e["args"]["op_name"]] += e["dur"] / runs / 1e3
            by_node[e["name"][:-len("_kernel_time")]] += e["dur"] / runs / 1e3
    os.remove(trace)
    return [sorted(d.items(), key=lambda kv: -kv[1]) for d in (by_op, by_node)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", default=None, help="default: the shipped network")
    ap.add_argument("--onnx", default=None, help="its export directory (exported into a temporary one when not given)")
    ap.add_argument("--every", type=int, default=25, help="keep every this many frames of the evaluation drives")
    ap.add_argument("--calibration-every", type=int, default=15)
    ap.add_argument("--profile", action="store_true", help="also print the float32 encoder's time per operator type")
    args = ap.parse_args()

    from fisheye_follow.model.shipped import shipped_checkpoint
    from fisheye_follow.runtime.export import ENCODER_FILE, OrtBackend, ensure_onnx

    ckpt = args.checkpoint or shipped_checkpoint()
    onnx_dir = ensure_onnx(ckpt, args.onnx)
    size = tuple(OrtBackend(onnx_dir, threads=1).cfg.image_size)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs; checkpoint {ckpt}")
    calib = expert_frames(CALIBRATION, args.calibration_every, size)
    evaluation = expert_frames(EVALUATION, args.every, size)
    print(f"calibration frames {len(calib)} ({', '.join(CALIBRATION)}); evaluation frames {len(evaluation)} "
          f"({', '.join(EVALUATION)})")
    work = Path(tempfile.mkdtemp(prefix="int8_encoder_"))
    try:
        reference = Path(onnx_dir) / ENCODER_FILE
        if args.profile:
            by_op, by_node = profile(reference, evaluation)
            print(f"float32 encoder, ms per run (1 thread; {sum(ms for _, ms in by_op):.1f} in all) by operator type:")
            for op, ms in by_op[:10]:
                print(f"  {op:20s} {ms:6.2f}")
            print("  and the slowest nodes (onnxruntime's names):")
            for node, ms in by_node[:6]:
                print(f"  {node[:64]:64s} {ms:6.2f}")
        print("| convolutions quantized | fp32 median / p99 (ms) | int8 median / p99 (ms) | int8 / fp32 | "
              "kept cells fp32 / int8 | cells differing, mean / max (frames with any) | BEV L1 difference, median / max |")
        print("|---|---|---|---|---|---|---|")
        for only_wide in (False, True):
            chosen = quantized(reference, work / ("wide.onnx" if only_wide else "all.onnx"), calib, only_wide)
            r = compare(reference, work / ("wide.onnx" if only_wide else "all.onnx"), evaluation)
            label = f"the wide ones ({len(chosen)})" if only_wide else f"all ({len(chosen)})"
            print(f"| {label} | {r['fp32_median_ms']:.1f} / {r['fp32_p99_ms']:.1f} | {r['int8_median_ms']:.1f} / "
                  f"{r['int8_p99_ms']:.1f} | {r['ratio']:.2f} | {r['cells_fp32']:.1f} / {r['cells_int8']:.1f} | "
                  f"{r['cells_differing_mean']:.2f} / {r['cells_differing_max']} ({r['frames_with_a_differing_cell']} "
                  f"of {len(evaluation)}) | {100 * r['bev_l1_relative_median']:.1f} % / "
                  f"{100 * r['bev_l1_relative_max']:.1f} % |")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
