"""A new velocity head on a trained network: more past frames, fitted on frozen frame embeddings.

The paper's velocity head reads the current frame and one frame a fixed interval (0.5 s) earlier.
From two frames it can tell how far the lead moved between them, the mean speed over the interval,
but not whether the lead is braking: behind a lead braking at 5 m/s^2 the shipped head reads the
lead's speed about 0.5 s late. A head that also reads frames at other intervals
(``ModelConfig.velocity_extra_s``) sees the lead's acceleration as well.

Everything else of the network stays as it is, so the head can be fitted alone: every frame of
every episode is encoded once with the frozen network (``encode_frame``, then ``bev_encoder`` on
each past frame warped into the current ego frame with the odometry, as the network does), and the
new head (the same MLP, wider input) is trained on those embeddings against the lead-speed labels
with the training loss's smooth L1. :func:`fit_velocity_head` writes a checkpoint with the new
config and head and every other weight bit for bit the input's; its report compares the old and
the new head on the test split's episodes.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from ..camera.default import default_rig
from ..data.episode_store import EpisodeReader, list_episodes, read_episode_meta
from ..errors import FisheyeFollowError
from ..sim.odometry import relative_pose
from .config import as_plain, config_from_dict, frames_back
from .geometry import warp_bev
from .head_fit import encode_episode, train_head, with_head
from .network import FollowNet

#: Lead accelerations (m/s^2) that split the report's rows: braking below -A, speeding up above A.
REPORT_ACCEL_MPS2 = 1.0


@dataclasses.dataclass
class EpisodeEmbeddings:
    """One episode: ``embeddings (T, 1 + P, E)`` float16 (the current frame, then one per past
    interval), the labels and the split."""

    name: str
    split: str
    embeddings: np.ndarray
    lead_speed_mps: np.ndarray  # (T,)
    lead_accel_mps2: np.ndarray  # (T,)
    lead_visible: np.ndarray  # (T,) bool


def past_frames(n: int, dt_s: float, intervals_s) -> np.ndarray:
    """``(n, P)`` frame index ``intervals_s[p]`` before each of ``n`` frames ``dt_s`` apart; clamped at
    the episode's first frame as the training clips and the engine clamp it."""
    k = np.array([frames_back(s, dt_s) for s in intervals_s], np.int64)
    return np.maximum(np.arange(n)[:, None] - k[None, :], 0)


@torch.no_grad()
def episode_embeddings(net: FollowNet, path, intervals_s, batch: int = 16) -> EpisodeEmbeddings:
    """Encode every frame of the episode at ``path`` once and embed it and its past frames."""
    meta = read_episode_meta(path)
    with EpisodeReader(path) as r:
        v = r.vectors()
    n = len(v["t_s"])
    bev = encode_episode(net, path, batch=batch)
    past = past_frames(n, float(meta["dt_s"]), intervals_s)
    emb = [net.bev_encoder(bev)]
    for p in range(past.shape[1]):
        rel = torch.tensor(np.array([relative_pose(tuple(v["odom_pose"][t]), tuple(v["odom_pose"][j]))
                                     for t, j in enumerate(past[:, p])]), dtype=torch.float32)
        emb.append(net.bev_encoder(warp_bev(bev[past[:, p]], rel, net.grid)))
    return EpisodeEmbeddings(Path(path).stem, str(meta["split"]), torch.stack(emb, 1).half().numpy(),
                             v["lead_speed_mps"].astype(np.float32), v["lead_accel_mps2"].astype(np.float32),
                             np.asarray(v["lead_visible_px"]) > 0)


def _head_errors(pred: np.ndarray, eps: list[EpisodeEmbeddings]) -> dict:
    """Mean |error| and mean error (m/s) of ``pred`` over the frames where the lead is in view: all,
    braking, speeding up, steady (|a| < 0.2 m/s^2)."""
    y = np.concatenate([e.lead_speed_mps for e in eps])
    a = np.concatenate([e.lead_accel_mps2 for e in eps])
    seen = np.concatenate([e.lead_visible for e in eps])
    rows = {}
    for name, sel in (("all", seen), ("braking", seen & (a < -REPORT_ACCEL_MPS2)),
                      ("speeding_up", seen & (a > REPORT_ACCEL_MPS2)), ("steady", seen & (np.abs(a) < 0.2))):
        err = pred[sel] - y[sel]
        rows[name] = {"frames": int(sel.sum()), "mae_mps": float(np.abs(err).mean()) if sel.any() else None,
                      "bias_mps": float(err.mean()) if sel.any() else None}
    return rows


def speed_loss(pred: torch.Tensor, speed: torch.Tensor) -> torch.Tensor:
    """The training loss's ``L_v``: smooth L1 of the head's ``(S, 1)`` output against ``(S,)`` speeds."""
    return F.smooth_l1_loss(pred[:, 0], speed)


def _inputs(eps: list[EpisodeEmbeddings], columns: list[int]) -> torch.Tensor:
    """``(frames, len(columns) * E)``: the embeddings of those columns (0: current), concatenated."""
    x = np.concatenate([e.embeddings[:, columns].reshape(len(e.embeddings), -1) for e in eps])
    return torch.from_numpy(x.astype(np.float32))


def fit_velocity_head(checkpoint, data_dirs, extra_s, out_path, epochs: int = 60, seed: int = 0,
                      progress: bool = True) -> dict:
    """Fit a velocity head that reads ``extra_s`` past frames besides the network's own interval on
    the episodes of ``data_dirs`` (train split; the test split is scored), write the network with it
    to ``out_path``; returns the report (also in the file, ``velocity_head_fit``)."""
    from tqdm import tqdm

    from .train import atomic_save, load_checkpoint

    net, ckpt = load_checkpoint(checkpoint)  # eval mode, float32 weights
    cfg = config_from_dict(ckpt["config"], str(checkpoint))
    extra = tuple(float(s) for s in extra_s)
    if cfg.model.velocity_extra_s:
        raise FisheyeFollowError(f"{checkpoint}: its velocity head already reads {list(cfg.model.velocity_extra_s)}")
    new_cfg = dataclasses.replace(cfg, model=dataclasses.replace(cfg.model, velocity_extra_s=extra))
    config_from_dict(as_plain(new_cfg), "velocity_extra_s")  # the config's own checks
    paths = [p for d in data_dirs for p in list_episodes(d)]
    if not paths:
        raise FisheyeFollowError(f"no episodes in {', '.join(map(str, data_dirs))}")
    intervals = (cfg.model.velocity_interval_s, *extra)
    eps = [episode_embeddings(net, p, intervals) for p in tqdm(paths, desc="embed frames", unit="episode",
                                                                disable=not progress)]
    train = [e for e in eps if e.split == "train"]
    test = [e for e in eps if e.split == "test"]
    if not train or not test:
        raise FisheyeFollowError(f"need episodes of both splits, got {len(train)} train and {len(test)} test")
    columns = list(range(len(intervals) + 1))  # current, the network's interval, then extra_s: the head's order

    torch.manual_seed(seed)
    new_net = FollowNet(new_cfg.model, default_rig())
    head = new_net.velocity_head
    losses = train_head(head, _inputs(train, columns), torch.from_numpy(np.concatenate([e.lead_speed_mps for e in train])),
                        epochs, seed, speed_loss)
    head.eval()
    with torch.no_grad():
        old_pred = net.velocity_head(_inputs(test, [0, 1]))[:, 0].numpy()
        new_pred = head(_inputs(test, columns))[:, 0].numpy()
    report = {"from": str(checkpoint), "data": [str(d) for d in data_dirs], "velocity_extra_s": list(extra),
              "epochs": epochs, "seed": seed, "episodes": {"train": len(train), "test": len(test)},
              "frames": {"train": int(sum(len(e.embeddings) for e in train)),
                         "test": int(sum(len(e.embeddings) for e in test))},
              "train_loss": {"first_epoch": losses[0], "last_epoch": losses[-1]}, "test": {"old": _head_errors(old_pred, test),
                                                       "new": _head_errors(new_pred, test)}}
    state = with_head(ckpt["model"], "velocity_head", head)
    payload = {"model": state, "config": as_plain(new_cfg), "step": int(ckpt["step"]),
               "format": ckpt["format"], "velocity_head_fit": report}
    if "supervisor" in ckpt:
        payload["supervisor"] = dict(ckpt["supervisor"])
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_save(payload, out)
    return report


def report_table(report: dict) -> str:
    """The old and the new head's errors on the test split, as Markdown."""
    lines = ["| head | frames | all: mean abs / mean (m/s) | braking | speeding up | steady |", "|---|---|---|---|---|---|"]
    for name, label in (("old", "the network's own"), ("new", f"+ {report['velocity_extra_s']} s")):
        r = report["test"][name]
        cell = lambda k: "-" if r[k]["mae_mps"] is None else f"{r[k]['mae_mps']:.3f} / {r[k]['bias_mps']:+.3f}"  # noqa: E731
        lines.append(f"| {label} | {r['all']['frames']} | {cell('all')} | {cell('braking')} | {cell('speeding_up')} | "
                     f"{cell('steady')} |")
    return "\n".join(lines)
