"""What lifting only the mask's largest blob costs the frame encoder on onnxruntime.

``StreamingEngine(lift_blob="largest")`` (``SupervisorConfig.lift_blob``, and ``"tracked"``) needs the export's
format 3: the encoder graph also returns the reduced masked cell features and the depth distribution,
and on a frame whose mask holds more than one blob ``OrtBackend`` pools the BEV again (PyTorch's sparse
``masked_voxel_pool`` on the largest blob). Timed here on one intra-op thread, interleaved in
alternating order over frames the expert drove (suite scenarios, every ``--every``-th step):

- the format-2 graph (its three outputs alone, exported here from the same network);
- the format-3 graph (five outputs) through ``OrtBackend.encode`` without a filter: what every agent
  runs;
- the same with ``keep_largest_blob``: the blob search on every frame, the pooling again on frames
  with a second blob;
- the pooling again alone, forced on every frame (its cost where it is needed).

    .venv/bin/python benchmarks/blob_lift_cost.py [--checkpoint C] [--onnx DIR] [--every 10]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

SCENES = ("route:0", "route_dusk:0", "roundabout:1", "narrow:2")


def expert_frames(specs, every: int, size_wh) -> list[torch.Tensor]:
    """``(1, 3, h, w)`` network inputs of every ``every``-th frame of the expert's drives."""
    from fisheye_follow.agents.expert import ExpertAgent
    from fisheye_follow.eval.closed_loop import run_episode
    from fisheye_follow.model.image_input import network_input

    frames, step = [], [0]

    def keep(sim, obs, info):
        step[0] += 1
        if step[0] % every == 0 and obs.image is not None:
            frames.append(network_input(obs.image, size_wh))

    for spec in specs:
        scenario, seed = spec.rsplit(":", 1)
        run_episode(ExpertAgent(), scenario, int(seed), render=True, frame_callback=keep)
    return frames


def three_output_graph(checkpoint, path: Path) -> None:
    """The format-2 encoder (bev, mask_logits, keep) of ``checkpoint``'s network, written to ``path``."""
    from fisheye_follow.model.train import load_checkpoint
    from fisheye_follow.runtime.export import DEFAULT_OPSET, FrameEncoder, _export_copy, _torch_export

    net, _ = load_checkpoint(checkpoint, "cpu")
    enc = FrameEncoder(_export_copy(net)).eval()
    w, h = net.cfg.image_size

    class FirstThree(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.enc = enc

        def forward(self, image):
            return self.enc(image)[:3]

    with torch.no_grad():
        _torch_export(FirstThree().eval(), (torch.rand(1, 3, h, w),), path, ["image"], ["bev", "mask_logits", "keep"],
                      DEFAULT_OPSET)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--checkpoint", default=None, help="default: the shipped checkpoint")
    ap.add_argument("--onnx", default=None, help="its export directory (exported into a temporary one when not given)")
    ap.add_argument("--every", type=int, default=10, help="keep every this many frames of the expert's drives")
    args = ap.parse_args()
    torch.set_num_threads(1)

    from fisheye_follow.model.geometry import masked_voxel_pool
    from fisheye_follow.model.mask_blob import keep_largest_blob
    from fisheye_follow.model.shipped import shipped_checkpoint
    from fisheye_follow.runtime.export import OrtBackend, _ort_session, ensure_onnx

    ckpt = args.checkpoint or shipped_checkpoint()
    backend = OrtBackend(ensure_onnx(ckpt, args.onnx), threads=1)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs; checkpoint {ckpt}")
    frames = expert_frames(SCENES, args.every, tuple(backend.cfg.image_size))
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "format2.onnx"
        three_output_graph(ckpt, old)
        s_old = _ort_session(old, 1)

        def fmt2(x):
            s_old.run(None, {"image": x.numpy()})

        def repool(x):
            _, _, keep, cells, depth = backend.encoder.run(None, {"image": x.numpy()})
            keep = keep_largest_blob(torch.from_numpy(keep.astype(bool)))
            t0 = time.perf_counter()
            masked_voxel_pool(torch.from_numpy(cells), torch.from_numpy(depth), keep, backend.frustum_index,
                              backend.grid)
            return time.perf_counter() - t0

        timed = {"format 2 graph (3 outputs)": fmt2,
                 "format 3 graph, OrtBackend.encode": lambda x: backend.encode(x),
                 "format 3, encode with keep_largest_blob": lambda x: backend.encode(x, keep_largest_blob)}
        times = {k: [] for k in timed}
        pool_s, blobs = [], 0
        for i, x in enumerate(frames):
            order = list(timed) if i % 2 == 0 else list(reversed(timed))
            for k in order:
                t0 = time.perf_counter()
                timed[k](x)
                times[k].append(time.perf_counter() - t0)
            pool_s.append(repool(x))
            whole = backend.encode(x)["keep"]
            blobs += int(not torch.equal(keep_largest_blob(whole), whole))
    base = statistics.median(times["format 2 graph (3 outputs)"][3:])
    print(f"{len(frames)} frames ({', '.join(SCENES)}, every {args.every}th), {blobs} with more than one blob; "
          "one intra-op thread, medians after 3 warm-up frames")
    print("| encoder call | median (ms) | p99 (ms) | / format 2 |")
    print("|---|---|---|---|")
    for k, t in times.items():
        ms = np.array(t[3:]) * 1e3
        print(f"| {k} | {np.median(ms):.2f} | {np.percentile(ms, 99):.2f} | {np.median(ms) / (base * 1e3):.3f} |")
    ms = np.array(pool_s[3:]) * 1e3
    print(f"| the pooling again alone (forced on every frame) | {np.median(ms):.3f} | {np.percentile(ms, 99):.3f} | |")


if __name__ == "__main__":
    main()
