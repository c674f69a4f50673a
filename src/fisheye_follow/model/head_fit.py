"""What the head refits share: a trained network's frames encoded once, a head trained on frozen inputs,
and the network's weights with one head replaced.

:mod:`~fisheye_follow.model.velocity_head_fit` and :mod:`~fisheye_follow.model.pose_head_fit` each fit one
head of a trained :class:`~fisheye_follow.model.network.FollowNet` and keep every other weight.
"""

from __future__ import annotations

import numpy as np
import torch

from ..data.episode_store import EpisodeReader
from .image_input import network_input
from .network import FollowNet


@torch.no_grad()
def encode_episode(net: FollowNet, path, keep_filter=None, batch: int = 16) -> torch.Tensor:
    """Every frame of the episode at ``path`` encoded once, in order: its BEV ``(T, C', NX, NY)``.
    ``keep_filter``: the engine's blob filter (:func:`~fisheye_follow.model.mask_blob.make_keep_filter`),
    given the frames one at a time in order, as the engine gives them (a tracked blob follows the stream)."""
    with EpisodeReader(path) as r:
        n = len(r.vectors()["t_s"])
        rgb = r.frames(list(range(n)), images=("rgb",))["rgb"]
    x = network_input(np.stack(rgb), net.cfg.image_size)  # resized as the engine resizes them
    one_by_one = None if keep_filter is None else (lambda keep: torch.cat([keep_filter(k[None]) for k in keep]))
    return torch.cat([net.encode_frame(x[i:i + batch], keep_filter=one_by_one)["bev"] for i in range(0, n, batch)])


def train_head(head: torch.nn.Module, x: torch.Tensor, y: torch.Tensor, epochs: int, seed: int, loss_fn,
               lr: float = 1e-3, weight_decay: float = 1e-3, batch: int = 256) -> list[float]:
    """AdamW with a cosine schedule on frozen inputs ``x (S, ...)`` against ``y (S, ...)``, ``loss_fn(head(x),
    y)`` per batch; the head is left in train mode. Returns the loss per epoch."""
    g = torch.Generator().manual_seed(seed)
    opt = torch.optim.AdamW(head.parameters(), lr, weight_decay=weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, max(1, epochs))
    losses = []
    head.train()
    for _ in range(epochs):
        perm, total = torch.randperm(len(y), generator=g), 0.0
        for i in range(0, len(y), batch):
            b = perm[i:i + batch]
            loss = loss_fn(head(x[b]), y[b])
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(b)
        sched.step()
        losses.append(total / len(y))
    return losses


def with_head(model_state: dict, name: str, head: torch.nn.Module) -> dict:
    """A copy of the checkpoint's ``model_state`` with the weights of its head ``name`` (e.g. ``"pose_head"``)
    replaced by ``head``'s, in the dtype the checkpoint stores that head in."""
    prefix = name + "."
    state = {k: v.clone() for k, v in model_state.items() if not k.startswith(prefix)}
    dtype = next(v.dtype for k, v in model_state.items() if k.startswith(prefix))
    state.update({prefix + k: v.detach().to(dtype) for k, v in head.state_dict().items()})
    return state
