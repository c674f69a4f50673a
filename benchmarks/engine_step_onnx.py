"""Per-step time of the streaming engine on onnxruntime (one thread) for several exports, interleaved
step by step on the same synthetic frames (``bench_runtime.py``'s drive, a lead stood in 8 m ahead);
medians of the whole step and of the fusion-and-planning call, the first 20 steps left out.

    .venv/bin/python benchmarks/engine_step_onnx.py out/onnx_a out/onnx_b   # fisheye-follow export --out DIR
"""
import platform
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_runtime import synthetic_frames, stand_in_lead
from fisheye_follow.runtime.engine import StreamingEngine
from fisheye_follow.runtime.export import OrtBackend
torch.set_num_threads(1)
engs = {d: StreamingEngine(OrtBackend(d, threads=1)) for d in sys.argv[1:]}
size = next(iter(engs.values())).cfg.image_size
times = {d: {"step": [], "plan": []} for d in engs}
for d, e in engs.items():  # time the planning call alone as well
    inner = e.backend.fuse_and_plan
    def timed(*a, _inner=inner, _d=d, **k):
        t0 = time.perf_counter(); out = _inner(*a, **k); times[_d]["plan"].append(time.perf_counter() - t0); return out
    e.backend.fuse_and_plan = timed
for k, (img, t, pose) in enumerate(synthetic_frames(size, 260)):
    for d in (list(engs) if k % 2 == 0 else list(engs)[::-1]):
        t0 = time.perf_counter(); engs[d].step(img, t, pose); dt = time.perf_counter() - t0
        stand_in_lead(engs[d], pose)
        if k >= 20: times[d]["step"].append(dt)
print(platform.processor() or platform.machine())
for d in engs:
    print(f"{d}: step median {1e3*np.median(times[d]['step']):.1f} ms, fusion+planning call median {1e3*np.median(times[d]['plan'][20:]):.2f} ms ({len(times[d]['step'])} steps)")
