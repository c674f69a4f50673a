"""Training: ``fisheye-follow train --config FILE --data DIR --out RUN [--resume]``.

One optimiser step takes ``batch_clips`` clips; every image of a clip is encoded once and shared by
the samples that need it (current frame, history, velocity partner). AdamW with linear warm-up and
cosine decay, gradient clipping, bf16 autocast where it helps, deterministic seeds and data order,
TensorBoard plus plain CSV/JSON logs, atomic checkpoints, ``--resume``. Under ``torchrun`` each
process takes its share of every step's clips and gradients are averaged by DistributedDataParallel
(gloo on the CPU, NCCL on GPUs).
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist

from ..camera.default import default_rig
from ..errors import FisheyeFollowError
from .config import Config, as_plain, config_from_dict, load_config
from .losses import follow_loss
from .network import FollowNet
from .train_data import ClipTrainingSet, collate_clips


# ----------------------------------------------------------------------------------------------
# devices, precision, seeds
# ----------------------------------------------------------------------------------------------
def pick_device() -> torch.device:
    if torch.cuda.is_available():
        local = int(os.environ.get("LOCAL_RANK", 0))
        torch.cuda.set_device(local)
        return torch.device("cuda", local)
    return torch.device("cpu")


def cpu_has_fast_bf16() -> bool:
    """True when the CPU has bf16 matrix units (AMX or AVX-512 BF16), where bf16 autocast pays off."""
    try:
        flags = open("/proc/cpuinfo").read()
    except OSError:
        return False
    return "amx_bf16" in flags or "avx512_bf16" in flags


def autocast_dtype(amp: str, device: torch.device) -> torch.dtype | None:
    """The autocast dtype for ``amp`` in {auto, bf16, fp16, off}. auto = bf16 on CUDA with bf16
    support and on CPUs with AMX / AVX-512 BF16 (measured faster here: BENCHMARKS.md), else off."""
    if amp == "off":
        return None
    if amp == "bf16":
        return torch.bfloat16
    if amp == "fp16":
        return torch.float16
    if amp == "auto":
        if device.type == "cuda" and torch.cuda.is_bf16_supported():
            return torch.bfloat16
        if device.type == "cpu" and cpu_has_fast_bf16():
            return torch.bfloat16
        return None
    raise FisheyeFollowError(f"train.amp must be auto, bf16, fp16 or off, got {amp!r}")


def seed_everything(seed: int) -> None:
    torch.manual_seed(seed)
    np.random.seed(seed % (2**32))


def build_model(cfg: Config, device: torch.device) -> FollowNet:
    torch.manual_seed(cfg.train.seed)
    return FollowNet(cfg.model, default_rig()).to(device)


# ----------------------------------------------------------------------------------------------
# one batch
# ----------------------------------------------------------------------------------------------
def to_device(batch: dict, device) -> dict:
    return {k: v.to(device, non_blocking=True) for k, v in batch.items()}


def gt_mask_probability(step: int, cfg: Config) -> float:
    """Share of images lifted with the ground-truth mask: 1 for the first ``gt_mask_steps`` steps,
    then falling linearly to 0 over ``gt_mask_fade_steps`` (0: a hard switch; ``None``: as many
    steps again). A fade avoids feeding the fusion empty BEVs while the mask head's probabilities
    are still below the threshold; the hard switch is what the shipped cpu run used."""
    n = cfg.train.gt_mask_steps
    if not cfg.model.use_mask or n <= 0:
        return 0.0
    fade = n if cfg.train.gt_mask_fade_steps is None else cfg.train.gt_mask_fade_steps
    if fade <= 0:
        return 1.0 if step < n else 0.0
    return float(min(1.0, max(0.0, 1.0 - (step - n) / fade)))


def forward_batch(net, batch: dict, cfg: Config, use_gt_mask, amp_dtype=None, step: int = 0):
    """Encode the clip images once, gather each sample's frames, fuse, plan; return loss and outputs.

    ``net`` is a :class:`FollowNet` or a DistributedDataParallel wrapping one. ``use_gt_mask``: a bool,
    or the probability that each image is lifted with the ground-truth mask (drawn from ``step``).
    """
    module = net.module if hasattr(net, "module") else net
    device = batch["images"].device
    images = batch["images"].float() / 255.0
    p = float(use_gt_mask)
    gt_mask = batch["lead_frac"] >= 0.5 if p > 0 else None
    use_gt = None
    if 0.0 < p < 1.0:
        g = torch.Generator().manual_seed(cfg.train.seed * 1_000_003 + step)
        use_gt = (torch.rand(images.shape[0], generator=g) < p).to(device)
    with torch.autocast(device.type, dtype=amp_dtype or torch.float32, enabled=amp_dtype is not None):
        out, enc = net(images, gt_mask, batch["current_idx"], batch["history_idx"], batch["history_rel"],
                       batch["velocity_idx"], batch["velocity_rel"], use_gt, batch.get("ego_motion"),
                       batch.get("velocity_extra_idx"), batch.get("velocity_extra_rel"))
    loss, terms = follow_loss(out, enc, batch, cfg, module.cell_valid)
    return loss, terms, out, enc


def _init_and_freeze(net, cfg: Config, resume: bool) -> list:
    """Load ``train.init_from`` (a fresh run only; a resumed run has its own weights) and freeze
    every parameter outside ``train.train_only``; returns the top-level modules left with no
    trainable parameter (kept in eval mode)."""
    t = cfg.train
    if t.init_from and not resume:
        src = Path(t.init_from)
        if not src.is_file():
            raise FisheyeFollowError(f"train.init_from: {src} not found")
        state = torch.load(src, map_location="cpu", weights_only=False)["model"]
        own = net.state_dict()
        bad = [k for k in state if k in own and own[k].shape != state[k].shape]
        if bad:
            raise FisheyeFollowError(f"train.init_from: {src} does not fit this model ({bad[:3]} differ in shape)")
        missing, unexpected = net.load_state_dict({k: v.float() if v.is_floating_point() else v
                                                   for k, v in state.items()}, strict=False)
        if unexpected:
            raise FisheyeFollowError(f"train.init_from: {src} has parameters this model lacks: {unexpected[:3]}")
    if not t.train_only:
        return []
    prefixes = tuple(t.train_only)
    for n, p in net.named_parameters():
        p.requires_grad_(n.startswith(prefixes))
    if not any(p.requires_grad for p in net.parameters()):
        raise FisheyeFollowError(f"train.train_only {list(prefixes)} matches no parameter")
    return [m for _, m in net.named_children() if not any(p.requires_grad for p in m.parameters())]


# ----------------------------------------------------------------------------------------------
# data order: a seeded permutation per epoch, resumable at any step
# ----------------------------------------------------------------------------------------------
def batch_indices(n_items: int, step: int, batch: int, seed: int, rank: int = 0, world: int = 1) -> list[int]:
    """Dataset indices of optimiser step ``step`` for process ``rank`` of ``world``."""
    per_step = batch * world
    steps_per_epoch = max(1, n_items // per_step)
    epoch, k = divmod(step, steps_per_epoch)
    perm = np.random.default_rng(seed + 1000 * epoch).permutation(n_items)
    start = k * per_step + rank * batch
    return [int(perm[(start + i) % n_items]) for i in range(batch)]


# ----------------------------------------------------------------------------------------------
# checkpoints
# ----------------------------------------------------------------------------------------------
def atomic_save(payload: dict, path: Path) -> Path:
    """``torch.save`` to a temporary file beside ``path``, then renamed over it: a reader never sees a
    half-written checkpoint, and a killed write leaves the old one."""
    tmp = path.with_name(path.name + ".tmp")
    torch.save(payload, tmp)
    os.replace(tmp, path)
    return path


def save_checkpoint(path: Path, net, opt, sched, step: int, cfg: Config, extra: dict | None = None,
                    weights_only_half: bool = False) -> Path:
    module = net.module if hasattr(net, "module") else net
    state = {k: (v.half() if weights_only_half and v.is_floating_point() else v)
             for k, v in module.state_dict().items()}
    payload = {"model": state, "config": as_plain(cfg), "step": step, "format": "fisheye-follow-checkpoint-1"}
    if opt is not None:
        payload["optimizer"] = opt.state_dict()
        payload["scheduler"] = sched.state_dict()
        payload["torch_rng"] = torch.get_rng_state()
    if extra:
        payload.update(extra)
    return atomic_save(payload, path)


def read_checkpoint(path, device="cpu", mmap: bool = False) -> dict:
    """The raw dict of a fisheye-follow checkpoint file (``mmap``: tensors mapped, not read); clear
    errors for a missing, unreadable or foreign file."""
    path = Path(path)
    if not path.exists():
        raise FisheyeFollowError(f"{path}: checkpoint not found")
    try:
        ckpt = torch.load(path, map_location=device, weights_only=False, mmap=mmap)
    except Exception as exc:  # a truncated or foreign file
        raise FisheyeFollowError(f"{path}: not a readable checkpoint ({exc.__class__.__name__}: {exc})") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != "fisheye-follow-checkpoint-1":
        raise FisheyeFollowError(f"{path}: not a fisheye-follow checkpoint")
    return ckpt


def load_checkpoint(path, device="cpu") -> tuple[FollowNet, dict]:
    """A model (eval mode) and the raw checkpoint dict."""
    ckpt = read_checkpoint(path, device)
    cfg = config_from_dict(ckpt["config"], str(path))
    net = FollowNet(cfg.model, default_rig())
    net.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in ckpt["model"].items()})
    return net.to(device).eval(), ckpt


def release_weights(checkpoint, out_path, supervisor: dict | None = None) -> Path:
    """Write ``checkpoint``'s weights as fp16 with its config and step (no optimiser state): the
    file that ships with the package. Loading it with :func:`load_checkpoint` gives float32 weights
    within fp16 rounding of the originals. ``supervisor``: the e2e supervisor fields (those that
    differ from the defaults) the network was measured with; agents built on the file use them
    unless told otherwise (:func:`~fisheye_follow.agents.e2e.checkpoint_supervisor`). A release
    of a release (new supervisor settings for the same weights) keeps the weights bit for bit and
    names the run the first release came from."""
    _, ckpt = load_checkpoint(checkpoint)
    state = {k: (v.half() if v.is_floating_point() else v) for k, v in ckpt["model"].items()}
    payload = {"model": state, "config": ckpt["config"], "step": int(ckpt["step"]),
               "format": "fisheye-follow-checkpoint-1", "released_from": ckpt.get("released_from", str(checkpoint))}
    for fit in ("velocity_head_fit", "pose_head_fit"):  # how a refitted head was made (model/*_head_fit.py)
        if fit in ckpt:
            payload[fit] = ckpt[fit]
    if supervisor:
        payload["supervisor"] = dict(supervisor)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    return atomic_save(payload, out)


# ----------------------------------------------------------------------------------------------
# logging
# ----------------------------------------------------------------------------------------------
class RunLog:
    """metrics.csv (append), metrics.jsonl, and TensorBoard when it is installed."""

    def __init__(self, out: Path, enabled: bool):
        self.enabled = enabled
        self.out = out
        self.tb = None
        if enabled:
            try:
                from torch.utils.tensorboard import SummaryWriter

                self.tb = SummaryWriter(str(out / "tensorboard"))
            except Exception:  # tensorboard missing: CSV and JSON still work
                self.tb = None

    def log(self, step: int, values: dict) -> None:
        if not self.enabled:
            return
        row = {"step": step, **values}
        path = self.out / "metrics.csv"
        new = not path.exists()
        with path.open("a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(row))
            if new:
                w.writeheader()
            w.writerow(row)
        with (self.out / "metrics.jsonl").open("a") as f:
            f.write(json.dumps(row) + "\n")
        if self.tb is not None:
            for k, v in values.items():
                if isinstance(v, (int, float)) and math.isfinite(v):
                    self.tb.add_scalar(k, v, step)

    def close(self):
        if self.tb is not None:
            self.tb.close()


# ----------------------------------------------------------------------------------------------
# the loop
# ----------------------------------------------------------------------------------------------
def lr_at(step: int, cfg: Config) -> float:
    t = cfg.train
    if step < t.warmup_steps:
        return (step + 1) / t.warmup_steps
    p = (step - t.warmup_steps) / max(1, t.steps - t.warmup_steps)
    return 0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * min(1.0, p)))


def train(config_path_or_cfg, data_root, out_dir, resume: bool = False, progress: bool = True,
          max_steps: int | None = None, eval_fn=None) -> dict:
    """Train (or resume) a run; returns the last logged values. ``max_steps`` stops early (tests)."""
    from tqdm import tqdm

    cfg = config_path_or_cfg if isinstance(config_path_or_cfg, Config) else load_config(config_path_or_cfg)
    distributed = "WORLD_SIZE" in os.environ and int(os.environ["WORLD_SIZE"]) > 1
    device = pick_device()
    if distributed:
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
        rank, world = dist.get_rank(), dist.get_world_size()
    else:
        rank, world = 0, 1
    out = Path(out_dir)
    if rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    ckpt_path = out / "checkpoint.pt"
    if ckpt_path.exists() and not resume:
        raise FisheyeFollowError(f"{out} already holds a run (checkpoint.pt); use --resume or another --out")
    seed_everything(cfg.train.seed)
    net = build_model(cfg, device)
    frozen = _init_and_freeze(net, cfg, resume)
    if cfg.train.freeze_bn_stats:
        frozen = frozen + [m for m in net.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    data = ClipTrainingSet(data_root, cfg, "train", seed=cfg.train.seed)
    backbone = [p for n, p in net.named_parameters() if n.startswith("backbone.") and p.requires_grad]
    rest = [p for n, p in net.named_parameters() if not n.startswith("backbone.") and p.requires_grad]
    opt = torch.optim.AdamW([{"params": backbone, "lr": cfg.train.lr * cfg.train.backbone_lr_scale},
                             {"params": rest, "lr": cfg.train.lr}], weight_decay=cfg.train.weight_decay)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: lr_at(s, cfg))
    step = 0
    if resume:
        if not ckpt_path.exists():
            raise FisheyeFollowError(f"{ckpt_path}: nothing to resume")
        ckpt = torch.load(ckpt_path, map_location=device, weights_only=False)
        net.load_state_dict(ckpt["model"])
        opt.load_state_dict(ckpt["optimizer"])
        sched.load_state_dict(ckpt["scheduler"])
        torch.set_rng_state(ckpt["torch_rng"])
        step = int(ckpt["step"])
    if rank == 0:
        (out / "config.json").write_text(json.dumps(as_plain(cfg), indent=2))
    runner = net
    if distributed:
        runner = torch.nn.parallel.DistributedDataParallel(net, find_unused_parameters=True)
    amp_dtype = autocast_dtype(cfg.train.amp, device)
    log = RunLog(out, rank == 0)
    last = {}
    total_steps = cfg.train.steps if max_steps is None else min(cfg.train.steps, step + max_steps)
    bar = tqdm(total=cfg.train.steps, initial=step, unit="step", desc="train", disable=not progress or rank != 0)
    pool = _Prefetcher(data, cfg, rank, world)
    t_last = time.perf_counter()
    try:
        while step < total_steps:
            net.train()
            for m in frozen:  # frozen parts (and with freeze_bn_stats every BatchNorm) keep their statistics
                m.eval()
            batch = to_device(pool.get(step), device)
            loss, terms, _, _ = forward_batch(runner, batch, cfg, gt_mask_probability(step, cfg), amp_dtype, step)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            gnorm = torch.nn.utils.clip_grad_norm_(net.parameters(), cfg.train.grad_clip)
            opt.step()
            sched.step()
            step += 1
            bar.update(1)
            if step % cfg.train.log_every == 0 or step == total_steps:
                now = time.perf_counter()
                last = {"loss": float(loss.detach()), **{f"loss_{k}": v for k, v in terms.items()},
                        "grad_norm": float(gnorm), "lr": opt.param_groups[1]["lr"],
                        "s_per_step": (now - t_last) / cfg.train.log_every, "images": int(batch["images"].shape[0])}
                t_last = now
                log.log(step, last)
                bar.set_postfix(loss=f"{last['loss']:.3f}", w=f"{terms.get('w', 0):.2f}")
            if rank == 0 and (step % cfg.train.checkpoint_every == 0 or step == total_steps):
                save_checkpoint(ckpt_path, net, opt, sched, step, cfg)
            if rank == 0 and eval_fn is not None and (step % cfg.train.eval_every == 0 or step == cfg.train.steps):
                values = eval_fn(net, step)
                log.log(step, {f"eval_{k}": v for k, v in values.items() if isinstance(v, (int, float))})
    finally:
        bar.close()
        pool.close()
        log.close()
        if distributed:
            dist.destroy_process_group()
    # a fingerprint of the weights: equal on every rank of a distributed run
    checksum = float(sum(p.detach().double().sum() for p in net.parameters()))
    return {"step": step, "weights_checksum": checksum, **last}


class _Prefetcher:
    """Loads the next steps' clips in background workers (the loader must not be the bottleneck)."""

    def __init__(self, data, cfg: Config, rank: int, world: int):
        self.data, self.cfg, self.rank, self.world = data, cfg, rank, world
        self.workers = cfg.train.workers
        self.pending: dict[int, object] = {}
        self.pool = None
        if self.workers > 0:
            import multiprocessing as mp

            # spawn, not fork: forking a process whose OpenMP threads already run can deadlock the
            # children. The dataset (episode index and label vectors) is sent to each worker once.
            self.pool = mp.get_context("spawn").Pool(self.workers, initializer=_init_worker, initargs=(data,))

    def _indices(self, step):
        return batch_indices(len(self.data), step, self.cfg.train.batch_clips, self.cfg.train.seed, self.rank,
                             self.world)

    def get(self, step: int) -> dict:
        if self.pool is None:
            return collate_clips([self.data[i] for i in self._indices(step)])
        for s in range(step, step + 2 * self.workers):
            if s not in self.pending:
                self.pending[s] = self.pool.apply_async(_load, (self._indices(s),))
        res = self.pending.pop(step).get()
        for s in [s for s in self.pending if s < step]:
            self.pending.pop(s)
        return res

    def close(self):
        if self.pool is not None:
            self.pool.terminate()
            self.pool.join()


_WORKER_DATA = None


def _init_worker(data):
    global _WORKER_DATA
    _WORKER_DATA = data
    torch.set_num_threads(1)


def _load(indices):
    return collate_clips([_WORKER_DATA[i] for i in indices])
