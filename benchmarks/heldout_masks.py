"""What the mask benchmarks (``mask_by_view.py``, ``geometric_range.py``) share: their command line,
the episodes they read, and the network's backbone and mask head run on every k-th frame of one."""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from fisheye_follow.data.episode_store import EpisodeReader, episode_id_of, list_episodes, read_episode_meta
from fisheye_follow.model.image_input import network_input
from fisheye_follow.model.train import load_checkpoint


def parser(doc: str) -> argparse.ArgumentParser:
    """``CHECKPOINT DATA [--split] [--every] [--ids FIRST LAST] [--out]``; a script adds its own."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("checkpoint")
    ap.add_argument("data")
    ap.add_argument("--split", default="test")
    ap.add_argument("--every", type=int, default=2, help="every k-th frame of an episode")
    ap.add_argument("--ids", type=int, nargs=2, default=None, metavar=("FIRST", "LAST"),
                    help="only episodes with ids in [FIRST, LAST]")
    ap.add_argument("--out", default=None, help="write the per-frame rows here (JSON)")
    return ap


def network_and_episodes(args):
    """The checkpoint's network (eval mode) and the episode paths of ``--split`` within ``--ids``."""
    net, _ = load_checkpoint(args.checkpoint)
    net.eval()
    paths = [p for p in list_episodes(args.data) if read_episode_meta(p)["split"] == args.split
             and (args.ids is None or args.ids[0] <= episode_id_of(p) <= args.ids[1])]
    return net, paths


@torch.no_grad()
def mask_frames(net, path, every: int):
    """Every ``every``-th frame of an episode: ``(vectors, frame indices, frames with rgb and
    instance_id, mask logits (B, Hf, Wf), kept cells (B, Hf, Wf) bool)``."""
    with EpisodeReader(path) as r:
        vec = r.vectors()
        idx = list(range(0, len(vec["t_s"]), every))
        fr = r.frames(idx, images=("rgb", "instance_id"))
    logits = net.mask_head(net.features(network_input(np.stack(fr["rgb"]), net.cfg.image_size)))[:, 0]
    return vec, idx, fr, logits, net.mask_keep(logits)


def write_rows(path, rows: list[dict]) -> None:
    if path:
        with open(path, "w") as f:
            json.dump(rows, f)
