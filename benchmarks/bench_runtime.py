"""Streaming inference on this machine: per-frame latency of the pipelines side by side, and memory
over a long drive.

Latency (one run, the pipelines interleaved frame by frame in a rotating order, batch 1, no grad):

1. the streaming engine on PyTorch fp32 (each frame encoded once, history from the sparse BEV cache);
2. the same under bf16 autocast;
3. the same on onnxruntime (the ``fisheye-follow export`` graphs, exported here into a temporary
   directory; their parity with PyTorch is printed);
4. the naive pipeline: every step re-encodes the current frame, the N sampled history frames and the
   velocity partner (and the velocity head's extra frames, for a network with ``velocity_extra_s``;
   one batch of N + 2 images or more), then fuses and plans (PyTorch fp32);
5. one backbone forward alone (EfficientNet + fusion convs, fp32 and bf16): the floor.

Memory: the fp32 engine over a long simulated drive (36,000 steps = 30 min at 20 Hz; ``--quick``
fewer): the BEV cache (frames, ``cache_bytes``) and the process's resident memory.

Frames are synthetic (a random texture that moves with the ego, timestamps 0.05 s apart, odometry
of a car at 10 m/s on a gentle curve). A random network lifts nothing through its mask, so unless
``--mask-fraction 0`` its mask head is set to keep about that fraction of the lens cells (a
lead-sized blob: 4 %), which gives the cache and the masked pooling a realistic load. The sampler
gets a lead 8 m ahead (a random network's own estimate is noise).

    .venv/bin/python benchmarks/bench_runtime.py [--quick] [--config configs/cpu.yaml] [--checkpoint C]
        [--drive-backend torch|onnxruntime]
"""

from __future__ import annotations

import argparse
import math
import platform
import tempfile
import time

import numpy as np
import torch

from fisheye_follow.camera import default_rig
from fisheye_follow.model.config import frames_back, load_config
from fisheye_follow.model.image_input import network_input
from fisheye_follow.model.network import FollowNet
from fisheye_follow.runtime.engine import FRAME_DT_S, StreamingEngine
from fisheye_follow.runtime.export import OrtBackend, export_onnx
from fisheye_follow.sampling import make_sampler
from fisheye_follow.sim.odometry import relative_pose

LEAD_AHEAD_M = 8.0
EGO_MOTION = (10.0, 0.1)  # odometry speed (m/s) and yaw rate (rad/s, the curve's largest) of the synthetic drive


def synthetic_frames(size, n, seed=0, speed_mps=10.0, curvature=0.01):
    """``(image, t_s, odometry pose)``; the texture scrolls one column per frame."""
    w, h = size
    rng = np.random.default_rng(seed)
    base = rng.integers(30, 220, (h, w + 64, 3)).astype(np.uint8)
    x = y = yaw = 0.0
    for k in range(n):
        img = np.ascontiguousarray(np.roll(base, -k, axis=1)[:, :w])
        yield img, k * FRAME_DT_S, (x, y, yaw)
        x += speed_mps * FRAME_DT_S * math.cos(yaw)
        y += speed_mps * FRAME_DT_S * math.sin(yaw)
        yaw += speed_mps * FRAME_DT_S * curvature * math.sin(k / 400.0)


def force_mask(net, frames, fraction):
    """Scale and shift the mask head's last layer so ~``fraction`` of the lens cells are lifted."""
    x = torch.cat([network_input(f[0], net.cfg.image_size) for f in frames])
    head = net.mask_head[-1]
    thr = net.cfg.mask_threshold
    with torch.no_grad():
        logits = lambda: net.encode_frame(x)["mask_logits"][:, net.cell_valid].flatten()  # noqa: E731
        head.weight *= 2.0 / logits().std()
        q = torch.quantile(logits(), 1.0 - fraction)
        head.bias += math.log(thr / (1 - thr)) - q
        kept = net.encode_frame(x)["keep"].float().mean(0).sum() / net.cell_valid.sum()
    return float(kept)


def stand_in_lead(eng, pose):
    eng.lead_xy_odom = np.array([pose[0] + LEAD_AHEAD_M * math.cos(pose[2]),
                                 pose[1] + LEAD_AHEAD_M * math.sin(pose[2])])
    eng.lead_distance = LEAD_AHEAD_M


class NaivePipeline:
    """No BEV cache: the raw images are kept, and every step encodes all the frames it uses."""

    def __init__(self, net):
        self.net = net
        m = net.cfg
        self.k_velocity = frames_back(m.velocity_interval_s, FRAME_DT_S)
        self.k_extra = [frames_back(s, FRAME_DT_S) for s in m.velocity_extra_s]
        self.sampler = make_sampler(m.sampler, m.n_history, m.sampler_sigma_m,
                                    frames_back(m.fixed_interval_s, FRAME_DT_S, at_least=1))
        self.images, self.odom, self.fid = {}, {}, -1
        self.lead_xy_odom, self.lead_distance = None, LEAD_AHEAD_M

    @torch.no_grad()
    def step(self, img, t, pose):
        self.fid += 1
        fid = self.fid
        self.images[fid], self.odom[fid] = network_input(img, self.net.cfg.image_size), pose
        lead = self.lead_xy_odom if self.lead_xy_odom is not None else np.array([pose[0] + 8.0, pose[1]])
        ids = [i if i in self.images else fid for i in self.sampler.update(fid, lead, self.lead_distance).frame_ids]
        vel, *extra = [max(fid - k, min(self.images)) for k in (self.k_velocity, *self.k_extra)]
        order = sorted(set(ids) | {vel, fid, *extra})
        bev = self.net.encode_frame(torch.cat([self.images[i] for i in order]))["bev"]
        at = {i: bev[j:j + 1] for j, i in enumerate(order)}
        rel = lambda i: torch.tensor([relative_pose(pose, self.odom[i])], dtype=torch.float32)  # noqa: E731
        motion = torch.tensor([EGO_MOTION], dtype=torch.float32) if self.net.cfg.planner_ego_motion else None
        out = self.net.fuse_and_plan(at[fid], [at[i] for i in ids], [rel(i) for i in ids], at[vel], rel(vel), motion,
                                     [at[i] for i in extra], [rel(i) for i in extra])
        keep = {q.frame_id for q in getattr(self.sampler, "queue", [])} | set(ids) | set(
            range(fid - max([self.k_velocity, *self.k_extra]), fid + 1))
        for i in [i for i in self.images if i not in keep]:
            del self.images[i], self.odom[i]
        return out


def rss_mib() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def pct(ts, q):
    return 1e3 * float(np.percentile(ts, q))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="configs/cpu.yaml")
    ap.add_argument("--checkpoint", default=None, help="a trained checkpoint (default: random weights)")
    ap.add_argument("--quick", action="store_true", help="30 timed frames and a 600-step drive")
    ap.add_argument("--steps", type=int, default=None, help="timed frames per pipeline (default 300, quick 30)")
    ap.add_argument("--drive-steps", type=int, default=None, help="memory drive (default 36000, quick 600)")
    ap.add_argument("--drive-backend", choices=["torch", "onnxruntime"], default="torch",
                    help="the engine's backend for the memory drive (onnxruntime: the same cache, half the time)")
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--mask-fraction", type=float, default=0.04)
    ap.add_argument("--threads", type=int, default=None, help="torch and onnxruntime threads (default: torch's)")
    args = ap.parse_args()
    steps = args.steps or (30 if args.quick else 300)
    drive = args.drive_steps or (600 if args.quick else 36_000)
    threads = args.threads or torch.get_num_threads()
    torch.set_num_threads(threads)

    if args.checkpoint:
        from fisheye_follow.model.train import load_checkpoint

        net, _ = load_checkpoint(args.checkpoint)
        cfg = net.cfg
    else:
        cfg = load_config(args.config).model
        torch.manual_seed(0)
        net = FollowNet(cfg, default_rig()).eval()
    size = cfg.image_size
    frames = list(synthetic_frames(size, args.warmup + steps))
    kept = force_mask(net, frames[:8], args.mask_fraction) if args.mask_fraction > 0 else float("nan")
    print(f"{args.checkpoint or args.config}: {size[0]}x{size[1]}, stride {cfg.feature_stride}, N={cfg.n_history} "
          f"({cfg.sampler}), threads {threads}, {platform.processor() or platform.machine()}; "
          f"lifted fraction of lens cells {kept:.3f}")

    tmp = tempfile.TemporaryDirectory(prefix="bench_onnx_")
    t0 = time.perf_counter()
    rep = export_onnx(net, tmp.name, frames=frames[:12], lead_ahead_m=LEAD_AHEAD_M, threads=threads)
    print(f"ONNX export + check {time.perf_counter() - t0:.1f} s; max abs diff: "
          + ", ".join(f"{r['output']} {r['max_abs_diff']:.1e}" for r in rep["parity"])
          + f"; mask cells that differ {rep['keep_mismatch_cells']} (at the threshold); within tolerance: {rep['ok']}")

    engines = {"engine, PyTorch fp32": StreamingEngine(net),
               "engine, PyTorch bf16 autocast": StreamingEngine(net, amp_dtype=torch.bfloat16),
               "engine, onnxruntime fp32": StreamingEngine(OrtBackend(tmp.name, threads=threads))}
    naive = NaivePipeline(net)

    def backbone(dtype):
        def run(img, t, pose):
            with torch.no_grad(), torch.autocast("cpu", dtype=dtype or torch.float32, enabled=dtype is not None):
                net.features(network_input(img, net.cfg.image_size))
        return run

    def engine_step(eng):
        def run(img, t, pose):
            eng.step(img, t, pose, EGO_MOTION)
            stand_in_lead(eng, pose)
        return run

    def naive_step(img, t, pose):
        naive.step(img, t, pose)

    fns = {name: engine_step(e) for name, e in engines.items()}
    fns[f"naive: re-encode current + {cfg.n_history} history + velocity frame, fp32"] = naive_step
    fns["backbone forward alone, fp32 (floor)"] = backbone(None)
    fns["backbone forward alone, bf16 autocast"] = backbone(torch.bfloat16)
    names = list(fns)
    times = {n: [] for n in names}
    for k, (img, t, pose) in enumerate(frames):
        for j in range(len(names)):
            name = names[(j + k) % len(names)]
            t0 = time.perf_counter()
            fns[name](img, t, pose)
            if k >= args.warmup:
                times[name].append(time.perf_counter() - t0)
    floor = np.median(times["backbone forward alone, fp32 (floor)"])
    print(f"\n### Per-frame latency, {steps} frames each, interleaved\n")
    print("| pipeline | median (ms) | p99 (ms) | median / backbone fp32 |")
    print("|---|---|---|---|")
    for n in names:
        print(f"| {n} | {pct(times[n], 50):.1f} | {pct(times[n], 99):.1f} | {np.median(times[n]) / floor:.2f} |")

    # memory over a long drive
    eng = StreamingEngine(net if args.drive_backend == "torch" else OrtBackend(tmp.name, threads=threads))
    marks = sorted({int(drive * f) for f in (0.01, 0.1, 0.25, 0.5, 0.75, 1.0)} - {0})
    rows, max_bytes, max_frames, rss0 = [], 0, 0, rss_mib()
    t0 = time.perf_counter()
    for k, (img, t, pose) in enumerate(synthetic_frames(size, drive, seed=1), start=1):
        eng.step(img, t, pose, EGO_MOTION)
        stand_in_lead(eng, pose)
        max_bytes, max_frames = max(max_bytes, eng.cache_bytes), max(max_frames, len(eng.cache))
        if k in marks:
            rows.append((k, len(eng.cache), eng.cache_bytes, max_frames, max_bytes, rss_mib()))
    wall = time.perf_counter() - t0
    print(f"\n### Memory of the fp32 engine ({args.drive_backend}) over a {drive}-step drive ({drive * FRAME_DT_S / 60:.1f} min at 20 Hz; "
          f"{wall:.0f} s wall; RSS before the drive {rss0:.0f} MiB)\n")
    print("| step | cached frames | cache_bytes | max cached frames so far | max cache_bytes so far | RSS (MiB) |")
    print("|---|---|---|---|---|---|")
    for k, n, b, mf, mb, r in rows:
        print(f"| {k} | {n} | {b / 1024:.1f} KiB | {mf} | {mb / 1024:.1f} KiB | {r:.0f} |")
    tmp.cleanup()


if __name__ == "__main__":
    main()
