"""The lead-pose head refitted on a trained network's frozen fused features.

The supervisor keeps the distance with the pose head's reading of the lead (x, y in the current ego
frame), and on the route most of the car's gap error is that reading's error (BENCHMARKS.md, "The
lead's fall fed forward"). The head is a small MLP on the temporal GRU's state; it was trained with
the whole network for a few thousand steps, far less than one pass over the data for the fine-tunes.
Refitting it alone on the frozen network's states is cheap: every frame of every episode is encoded
once (``encode_frame`` with the engine's blob filter), its history frames picked by the network's
sampler, warped into the current ego frame and embedded, and the GRU run over them; the head, started
from its trained weights, is then fitted to those states with the training loss's ``L_p`` (L1 on x
and y, on the wrapped yaw), against the labels of every frame of each sample as in training.

Which history (``history``): ``"engine"`` (the default) runs the episode's frames through a
:class:`~fisheye_follow.runtime.engine.StreamingEngine`, so the sampler reads the network's own lead
estimates, a frame late, as in closed loop, and the states are the ones the car sees. ``"labels"``
picks it as training does, on the labelled lead positions with the training noise. The two differ:
that noise was drawn afresh each frame for every network trained so far (``lead_position_noise_corr_s``
0), so the lead seems to travel further than it does, the sampler enqueues sooner, and the history it
picks is about half as old as the engine's (5 frames back on average against 11 on the shipped file); a
head fitted on it reads the engine's states long (``benchmarks/engine_pose_bias.py``).

:func:`fit_pose_head` writes a checkpoint with the new head and every other weight bit for bit the
input's; its report compares the old and the new head on the test split: the current frame's
position error, the gap's (range) error, and the spread of the gap's bias from episode to episode
(the scene bias of ``BENCHMARKS.md``, "The network's gap bias is the scene's").
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
from pathlib import Path

import numpy as np
import torch

from ..data.episode_store import EpisodeReader, list_episodes, read_episode_meta
from ..errors import FisheyeFollowError
from ..sampling import make_sampler, sample_episode
from ..sim.odometry import relative_pose
from .config import frames_back
from .geometry import warp_bev
from .head_fit import encode_episode, train_head, with_head
from .mask_blob import make_keep_filter
from .network import FollowNet, yaw_error
from .train_data import noisy_lead_xy_odom

#: A training checkpoint's keys that belong to its optimisation, not to the network: a refitted file
#: leaves them out (resuming that training from it would mix the old head's moments with the new head).
TRAINING_STATE = ("optimizer", "scheduler", "torch_rng")

#: Ranges (m, rear axle to the lead's rear axle: longer than the bumper gap) of the report's columns.
REPORT_RANGE_BINS_M = (0.0, 6.0, 8.0, 10.0, 12.0, 1e9)


@dataclasses.dataclass
class EpisodeStates:
    """One episode: the GRU state after each frame of every sample ``states (T, N + 1, H)`` float16
    (history oldest first, the current frame last) and the lead pose labels of those frames in the
    sample's current ego frame ``labels (T, N + 1, 3)`` (x, y m; yaw rad); ``history (T, N)`` the
    frames the sampler picked."""

    name: str
    split: str
    states: np.ndarray
    labels: np.ndarray
    history: np.ndarray
    lead_visible: np.ndarray  # (T,) bool: the lead in view in the current frame


#: Where the history frames of :func:`episode_states` come from (see the module docstring).
HISTORY_SOURCES = ("engine", "labels")


def _check_history(history: str) -> None:
    if history not in HISTORY_SOURCES:
        raise FisheyeFollowError(f"history must be one of {', '.join(HISTORY_SOURCES)}, got {history!r}")


@torch.no_grad()
def engine_history(net: FollowNet, path, lift_blob: str) -> tuple[torch.Tensor, np.ndarray]:
    """The episode at ``path`` streamed through a :class:`~fisheye_follow.runtime.engine.StreamingEngine`
    (PyTorch, the blob filter ``lift_blob``): each frame's BEV ``(T, C', NX, NY)`` and the history frames
    its sampler picked ``(T, N)``, on the network's own lead estimates."""
    from ..runtime.engine import StreamingEngine, TorchBackend  # the engine is built on the model

    class Recording(TorchBackend):
        def __init__(self):
            super().__init__(net)
            self.bevs = []

        def encode(self, image, keep_filter=None):
            enc = super().encode(image, keep_filter)
            self.bevs.append(enc["bev"][0])
            return enc

    backend = Recording()
    engine = StreamingEngine(backend, lift_blob=lift_blob)
    with EpisodeReader(path) as r:
        v = r.vectors()
        rgb = r.frames(list(range(len(v["t_s"]))), images=("rgb",))["rgb"]
    hist = []
    for k, image in enumerate(rgb):
        out = engine.step(image, float(v["t_s"][k]), tuple(v["odom_pose"][k]),
                          (float(v["odom_speed_mps"][k]), float(v["odom_yaw_rate_radps"][k])))
        if out.lead_pose is None:
            raise FisheyeFollowError(f"{path}: frame {k}: the engine refused it ({'; '.join(out.faults)})")
        hist.append(out.history_ids)
    return torch.stack(backend.bevs), np.array(hist, np.int64)


@torch.no_grad()
def episode_states(net: FollowNet, path, lift_blob: str, noise_m: float, seed: int, batch: int = 16,
                   history: str = "engine", noise_corr_s: float = 0.0) -> EpisodeStates:
    """The frozen network's GRU states over every frame of the episode at ``path`` (see the module
    docstring); ``history``: one of :data:`HISTORY_SOURCES`; ``noise_m``, ``noise_corr_s``, ``seed``: the
    noise on the labelled lead positions the ``"labels"`` sampler reads (as in training:
    :func:`~fisheye_follow.model.train_data.noisy_lead_xy_odom`)."""
    _check_history(history)
    meta = read_episode_meta(path)
    with EpisodeReader(path) as r:
        v = r.vectors()
    m, n = net.cfg, len(v["t_s"])
    if history == "engine":
        bev, hist = engine_history(net, path, lift_blob)
    else:
        bev = encode_episode(net, path, keep_filter=make_keep_filter(lift_blob), batch=batch)
        sampler = make_sampler(m.sampler, m.n_history, m.sampler_sigma_m,
                               frames_back(m.fixed_interval_s, float(meta["dt_s"]), at_least=1))
        lead_xy, dist = noisy_lead_xy_odom(v, noise_m, np.random.default_rng(seed), noise_corr_s, float(meta["dt_s"]))
        hist = np.array([h.frame_ids for h in sample_episode(sampler, lead_xy, dist)], np.int64)  # (T, N)
    frames = np.concatenate([hist, np.arange(n)[:, None]], 1)  # (T, N + 1)
    rel = torch.tensor(np.array([[relative_pose(tuple(v["odom_pose"][k]), tuple(v["odom_pose"][j])) for j in row]
                                 for k, row in enumerate(hist)]), dtype=torch.float32)  # (T, N, 3)
    past = [net.bev_encoder(warp_bev(bev[hist[:, i]], rel[:, i], net.grid)) for i in range(hist.shape[1])]
    h = bev.new_zeros(n, m.fusion_hidden)
    states = []
    for emb in [*past, net.bev_encoder(bev)]:
        h = net.fusion(emb, h)
        states.append(h)
    labels = np.array([[relative_pose(tuple(v["ego_pose_world"][k]), tuple(v["lead_pose_world"][j])) for j in row]
                       for k, row in enumerate(frames)], np.float32)
    return EpisodeStates(Path(path).stem, str(meta["split"]), torch.stack(states, 1).half().numpy(), labels, hist,
                         np.asarray(v["lead_visible_px"]) > 0)


def cached_states(net: FollowNet, path, lift_blob: str, noise_m: float, seed: int, cache_dir,
                  key: str, history: str = "engine", noise_corr_s: float = 0.0) -> EpisodeStates:
    """:func:`episode_states`, kept in ``cache_dir/<episode>.npz`` under ``key`` (the network and the
    settings that made them): a later fit with the same key reads them instead of encoding again."""
    f = Path(cache_dir) / f"{Path(path).stem}.npz"
    if f.exists():
        with np.load(f) as z:
            if str(z["key"]) == key:
                return EpisodeStates(str(z["name"]), str(z["split"]), z["states"], z["labels"], z["history"],
                                     z["lead_visible"])
    st = episode_states(net, path, lift_blob, noise_m, seed, history=history, noise_corr_s=noise_corr_s)
    f.parent.mkdir(parents=True, exist_ok=True)
    tmp = f.with_suffix(".tmp.npz")
    np.savez(tmp, key=key, **dataclasses.asdict(st))
    tmp.replace(f)
    return st


def pose_loss(pred: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
    """The training loss's ``L_p`` on ``(..., 3)`` poses: mean L1 of x and y plus mean |wrapped yaw error|."""
    return (pred[..., :2] - labels[..., :2]).abs().mean() + yaw_error(pred[..., 2], labels[..., 2]).abs().mean()


def _current(eps: list[EpisodeStates]) -> tuple[torch.Tensor, np.ndarray, np.ndarray]:
    """The current frames where the lead is in view: states ``(F, H)``, labels ``(F, 3)``, episode of each."""
    x = np.concatenate([e.states[e.lead_visible, -1] for e in eps]).astype(np.float32)
    y = np.concatenate([e.labels[e.lead_visible, -1] for e in eps])
    ep = np.concatenate([np.full(int(e.lead_visible.sum()), i) for i, e in enumerate(eps)])
    return torch.from_numpy(x), y, ep


@torch.no_grad()
def head_errors(head: torch.nn.Module, eps: list[EpisodeStates]) -> dict:
    """The current frame's errors over the frames with the lead in view: position mean |error| (m), range
    (rear axle to the lead's rear axle) mean |error| and mean, per range bin, and the spread (std) of the
    per-episode mean range error over episodes of at least 20 such frames."""
    x, y, ep = _current(eps)
    pred = head(x).numpy()
    pos = np.linalg.norm(pred[:, :2] - y[:, :2], axis=1)
    true_r = np.linalg.norm(y[:, :2], axis=1)
    err = np.linalg.norm(pred[:, :2], axis=1) - true_r
    dyaw = pred[:, 2] - y[:, 2]
    bins = []
    for lo, hi in zip(REPORT_RANGE_BINS_M[:-1], REPORT_RANGE_BINS_M[1:]):
        s = (true_r >= lo) & (true_r < hi)
        bins.append({"from_m": lo, "to_m": hi, "frames": int(s.sum()),
                     "range_mae_m": float(np.abs(err[s]).mean()) if s.any() else None,
                     "range_bias_m": float(err[s].mean()) if s.any() else None})
    per_ep = [float(err[ep == i].mean()) for i in np.unique(ep) if (ep == i).sum() >= 20]
    return {"frames": int(len(y)), "position_mae_m": float(pos.mean()), "range_mae_m": float(np.abs(err).mean()),
            "range_bias_m": float(err.mean()),
            "yaw_mae_rad": float(np.abs(np.arctan2(np.sin(dyaw), np.cos(dyaw))).mean()),
            "episode_bias_std_m": float(np.std(per_ep)) if per_ep else None, "episodes": len(per_ep), "by_range": bins}


def fit_pose_head(checkpoint, data_dirs, out_path, epochs: int = 30, seed: int = 0, lift_blob: str | None = None,
                  lr: float = 3e-4, cache_dir=None, progress: bool = True, history: str = "engine") -> dict:
    """Refit the pose head of ``checkpoint`` on the train split of ``data_dirs`` (the test split is scored)
    and write the network with it to ``out_path``; returns the report (also in the file, ``pose_head_fit``).
    ``lift_blob``: the engine's blob filter while encoding (default: the one the file was released with).
    ``cache_dir``: keep each episode's states there (:func:`cached_states`), for fits with other epochs
    or learning rates. ``history``: where each sample's history frames come from (:data:`HISTORY_SOURCES`)."""
    from tqdm import tqdm

    from ..agents.e2e import checkpoint_supervisor
    from .train import atomic_save, load_checkpoint

    net, ckpt = load_checkpoint(checkpoint)  # eval mode, float32 weights
    if lift_blob is None:
        lift_blob = checkpoint_supervisor(checkpoint).lift_blob
    _check_history(history)
    paths = [p for d in data_dirs for p in list_episodes(d)]
    if not paths:
        raise FisheyeFollowError(f"no episodes in {', '.join(map(str, data_dirs))}")
    train_cfg = ckpt["config"].get("train", {})
    noise = float(train_cfg.get("lead_position_noise_m", 0.2))
    corr = float(train_cfg.get("lead_position_noise_corr_s", 0.0))
    digest = hashlib.sha256(Path(checkpoint).read_bytes()).hexdigest()[:16]
    eps = []
    for i, p in enumerate(tqdm(paths, desc="encode frames", unit="episode", disable=not progress)):
        ep_seed = seed * 100003 + i
        if cache_dir is None:
            eps.append(episode_states(net, p, lift_blob, noise, ep_seed, history=history, noise_corr_s=corr))
        else:
            key = f"{digest}|{lift_blob}|{history}|{noise}|{corr}|{ep_seed}|{Path(p).stat().st_size}"
            eps.append(cached_states(net, p, lift_blob, noise, ep_seed, cache_dir, key, history=history,
                                     noise_corr_s=corr))
    train = [e for e in eps if e.split == "train"]
    test = [e for e in eps if e.split == "test"]
    if not train or not test:
        raise FisheyeFollowError(f"need episodes of both splits, got {len(train)} train and {len(test)} test")
    x = torch.from_numpy(np.concatenate([e.states.reshape(-1, e.states.shape[-1]) for e in train]).astype(np.float32))
    y = torch.from_numpy(np.concatenate([e.labels.reshape(-1, 3) for e in train]))
    old_head = net.pose_head
    head = copy.deepcopy(old_head)  # from the trained head
    losses = train_head(head, x, y, epochs, seed, pose_loss, lr=lr)
    head.eval()
    report = {"from": str(checkpoint), "data": [str(d) for d in data_dirs], "lift_blob": lift_blob,
              "history": history, "epochs": epochs,
              "lr": lr, "seed": seed, "episodes": {"train": len(train), "test": len(test)},
              "samples": {"train": int(len(y))},
              "train_loss": {"first_epoch": losses[0], "last_epoch": losses[-1]},
              "test": {"old": head_errors(old_head, test), "new": head_errors(head, test)},
              "train_fit": {"old": head_errors(old_head, train), "new": head_errors(head, train)}}
    state = with_head(ckpt["model"], "pose_head", head)
    payload = {k: v for k, v in ckpt.items() if k not in ("model", *TRAINING_STATE)}
    payload.update({"model": state, "pose_head_fit": report})
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_save(payload, out)
    return report


def report_table(report: dict) -> str:
    """The old and the new head on the test split (and on the train split it was fitted to), as Markdown."""
    bins = report["test"]["old"]["by_range"]
    heads = [f"{b['from_m']:g}-{b['to_m']:g} m" if b["to_m"] < 1e8 else f">= {b['from_m']:g} m" for b in bins]
    lines = ["| head | split | frames | position (m) | range: mean abs / mean (m) | episode bias std (m) | "
             + " | ".join(heads) + " |", "|---" * (6 + len(heads)) + "|"]
    for split, key in (("test", "test"), ("train", "train_fit")):
        for name, label in (("old", "the network's own"), ("new", "refitted")):
            r = report[key][name]
            cells = ["-" if b["range_mae_m"] is None
                     else f"{b['range_mae_m']:.3f} / {b['range_bias_m']:+.3f} ({b['frames']})" for b in r["by_range"]]
            std = "-" if r["episode_bias_std_m"] is None else f"{r['episode_bias_std_m']:.3f} ({r['episodes']})"
            lines.append(f"| {label} | {split} | {r['frames']} | {r['position_mae_m']:.3f} | {r['range_mae_m']:.3f} / "
                         f"{r['range_bias_m']:+.3f} | {std} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
