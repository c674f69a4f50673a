"""Dataset size on disk and loader throughput, against what training consumes.

    .venv/bin/python benchmarks/bench_data.py data/ds_v1 [--config configs/cpu.yaml]

Generation speed is printed by `fisheye-follow generate` itself (frames/s over the whole run).
"""

from __future__ import annotations

import argparse
import statistics
import time

from fisheye_follow.data.clips import loader_throughput
from fisheye_follow.data.episode_store import EpisodeReader, list_episodes
from fisheye_follow.model.config import load_config
from fisheye_follow.model.train_data import ClipTrainingSet, collate_clips


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("root")
    ap.add_argument("--config", default="configs/cpu.yaml")
    ap.add_argument("--items", type=int, default=20)
    args = ap.parse_args()
    files = list_episodes(args.root)
    frames = 0
    for p in files:
        with EpisodeReader(p, validate=False, verify_crc=False) as r:
            frames += len(r)
    size = sum(p.stat().st_size for p in files)
    print(f"| episodes | {len(files)} |\n| frames | {frames} |\n| bytes per frame | {size / frames / 1024:.1f} KiB |"
          f"\n| dataset size | {size / 2**30:.2f} GiB |")
    cfg = load_config(args.config)
    t0 = time.perf_counter()
    ds = ClipTrainingSet(args.root, cfg, "train")
    print(f"| training index (sampler over every episode) | {time.perf_counter() - t0:.1f} s |")
    times, images = [], 0
    for i in range(args.items):
        t0 = time.perf_counter()
        b = collate_clips([ds[(i * 37) % len(ds)]])
        times.append(time.perf_counter() - t0)
        images += b["images"].shape[0]
    per_image = sum(times) / images
    print(f"| training clips, one process | {1 / per_image:.0f} images/s ({1e3 * statistics.median(times):.0f} ms "
          f"per clip of {images / args.items:.1f} images) |")
    fps = loader_throughput(args.root, "train", batch_size=4, num_workers=2, max_batches=10, clip_len=8, stride=8)
    print(f"| ClipDataset, DataLoader with 2 workers | {fps:.0f} frames/s |")


if __name__ == "__main__":
    main()
