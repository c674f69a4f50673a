"""PyTorch loader of training clips: ``clip_len`` consecutive frames of one episode.

A clip is the unit of training so that each image is encoded once per clip and the temporal model
sees a contiguous history. Windows start every ``stride`` frames inside each episode and never
cross an episode boundary; an episode shorter than ``clip_len`` gives no clip, and the last
``(N - clip_len) % stride`` frames of an episode are only reached by earlier windows.

Targets on the feature grid (``depth_stride`` = ``ds``; the grid is ``(H / ds, W / ds)`` of the
*output* image, computed from the full-resolution stored labels, each cell covering a
``k x k`` block of stored pixels with ``k = H_stored / (H_out / ds)``, which must be an integer):

- ``depth_m``: with ``depth_pool="min"`` (default), the nearest in-lens surface in the cell. At an
  object's silhouette this keeps the foreground (the lead car, not the road behind it), which is
  the depth that goes with a cell whose lead fraction is > 0; on the open road it is the nearest
  row of the cell, slightly short of the centre's depth. ``"nearest"`` takes the pixel at the
  cell's centre (row/column ``i * k + k // 2``) instead. Sky is :data:`SKY_DEPTH_M` (1000 m, beyond
  any stored finite depth of <= 655.34 m, so ``depth_m >= SKY_DEPTH_M`` means sky and no loss sees an
  ``inf``); cells with no in-lens pixel are 0.
- ``valid_mask``: 1.0 where ``depth_m`` is defined, i.e. the cell has at least one pixel inside the
  lens circle ("min") / its centre pixel is inside ("nearest"); else 0.0.
- ``lead_mask``: the fraction (0..1) of the cell's pixels that see the lead (``instance_id == 1``),
  a soft target; threshold it at 0.5 for a binary mask.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from pathlib import Path

import cv2
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

from .episode_store import EpisodeReader, list_episodes
from .schema import LEAD_INSTANCE_ID, VECTOR_NAMES

SKY_DEPTH_M = 1000.0


def _block_reduce(a: np.ndarray, ky: int, kx: int, op) -> np.ndarray:
    """``op``-reduce ``(..., H, W)`` over ``ky x kx`` blocks -> ``(..., H / ky, W / kx)``.

    Strided elementwise ops; several times faster than ``reshape(...).min(axis=(-3, -1))``.
    """
    cols = a[..., 0::kx].copy()
    for j in range(1, kx):
        op(cols, a[..., j::kx], out=cols)
    out = cols[..., 0::ky, :].copy()
    for i in range(1, ky):
        op(out, cols[..., i::ky, :], out=out)
    return out


class ClipDataset(Dataset):
    """Clips of one split of the dataset at ``root``.

    Every episode is opened once in ``__init__`` (cheap validation, see
    :class:`~.episode_store.EpisodeReader`): a broken episode raises
    :class:`~.schema.BrokenEpisodeError` naming its file instead of being skipped. Frame data is
    read lazily in the worker that needs it, with the frame's CRC32 verified.

    Item (``T = clip_len``, ``h, w = H / ds, W / ds`` of the output image):

    - ``image (T, 3, H, W) float32`` in [0, 1], RGB;
    - ``depth_m (T, h, w) float32`` and ``valid_mask (T, h, w) float32`` (if ``with_depth``);
    - ``lead_mask (T, h, w) float32`` (if ``with_mask``);
    - every per-frame vector of the schema as ``float32 (T, ...)`` (``t_s``, ``ego_pose_world``,
      ``odom_pose``, ``lead_pose_ego``, ``waypoints_ego``, ...);
    - ``episode_id``, ``start_index`` (int64 scalars), ``dt_s`` (float32 scalar).
    """

    def __init__(self, root, split: str | None = "train", clip_len: int = 16, stride: int = 8,
                 image_size: tuple[int, int] | None = None, depth_stride: int = 4, with_depth: bool = True,
                 with_mask: bool = True, depth_pool: str = "min", episode_ids=None, max_open_files: int = 16):
        if clip_len < 1 or stride < 1 or depth_stride < 1:
            raise ValueError("clip_len, stride and depth_stride must be >= 1")
        if depth_pool not in ("min", "nearest"):
            raise ValueError("depth_pool must be 'min' or 'nearest'")
        if split not in ("train", "test", None, "all"):
            raise ValueError("split must be 'train', 'test' or None (all)")
        self.root = Path(root)
        self.split = None if split == "all" else split
        self.clip_len, self.stride, self.depth_stride = int(clip_len), int(stride), int(depth_stride)
        self.image_size = None if image_size is None else (int(image_size[0]), int(image_size[1]))
        self.with_depth, self.with_mask, self.depth_pool = with_depth, with_mask, depth_pool
        self.max_open_files = max(1, int(max_open_files))
        wanted = None if episode_ids is None else {int(e) for e in episode_ids}
        self.episodes: list[dict] = []
        index = []
        for path in list_episodes(self.root):
            reader = EpisodeReader(path)
            meta = reader.meta  # opens and validates (raises BrokenEpisodeError)
            reader.close()
            if self.split is not None and meta["split"] != self.split:
                continue
            if wanted is not None and int(meta["episode_id"]) not in wanted:
                continue
            h, w = int(meta["height"]), int(meta["width"])
            self._grid_factor(h, w)  # raises early if the sizes do not fit
            e = len(self.episodes)
            self.episodes.append({"path": str(path), "episode_id": int(meta["episode_id"]), "n_frames": int(meta["n_frames"]),
                                  "height": h, "width": w, "dt_s": float(meta["dt_s"]), "scenario": meta["scenario"]})
            for s in range(0, int(meta["n_frames"]) - self.clip_len + 1, self.stride):
                index.append((e, s))
        self.index = np.asarray(index, np.int64).reshape(-1, 2)
        self._readers: OrderedDict = OrderedDict()

    # ------------------------------------------------------------------ sizes
    def output_size(self, h: int, w: int) -> tuple[int, int]:
        """(H, W) of the output image for stored frames of ``h x w``."""
        return (h, w) if self.image_size is None else (self.image_size[1], self.image_size[0])

    def _grid_factor(self, h: int, w: int) -> tuple[int, int, int, int]:
        oh, ow = self.output_size(h, w)
        ds = self.depth_stride
        if oh % ds or ow % ds:
            raise ValueError(f"output image {ow}x{oh} is not divisible by depth_stride {ds}")
        gh, gw = oh // ds, ow // ds
        if h % gh or w % gw:
            raise ValueError(f"stored frames {w}x{h} are not an integer multiple of the {gw}x{gh} target grid "
                             f"(image_size {ow}x{oh}, depth_stride {ds})")
        return gh, gw, h // gh, w // gw

    def __len__(self) -> int:
        return len(self.index)

    # ------------------------------------------------------------------ readers (per process)
    def __getstate__(self):
        state = self.__dict__.copy()
        state["_readers"] = OrderedDict()
        return state

    def _reader(self, e: int) -> EpisodeReader:
        r = self._readers.pop(e, None)
        if r is None:
            r = EpisodeReader(self.episodes[e]["path"])
            while len(self._readers) >= self.max_open_files:
                self._readers.popitem(last=False)[1].close()
        self._readers[e] = r
        return r

    # ------------------------------------------------------------------ items
    def __getitem__(self, k: int) -> dict[str, torch.Tensor]:
        e, start = (int(v) for v in self.index[k])
        ep = self.episodes[e]
        fr = self._reader(e).frames(range(start, start + self.clip_len))
        h, w = ep["height"], ep["width"]
        oh, ow = self.output_size(h, w)
        rgb = fr["rgb"]
        if (oh, ow) != (h, w):
            rgb = np.stack([cv2.resize(im, (ow, oh), interpolation=cv2.INTER_AREA) for im in rgb])
        # uint8 transpose first (1 byte per value), then one float conversion
        image = torch.from_numpy(np.ascontiguousarray(rgb.transpose(0, 3, 1, 2))).to(torch.float32)
        out: dict[str, torch.Tensor] = {"image": image.mul_(1.0 / 255.0)}
        gh, gw, ky, kx = self._grid_factor(h, w)
        depth = fr["depth_m"]
        # sky -> SKY_DEPTH_M and outside the lens -> inf, so that one min says both depth and validity
        prep = np.where(depth == 0, np.float32(np.inf), np.minimum(depth, np.float32(SKY_DEPTH_M)))
        if self.depth_pool == "min":
            d = _block_reduce(prep, ky, kx, np.minimum)
        else:
            d = prep[:, ky // 2::ky, kx // 2::kx]
        valid = np.isfinite(d)
        d = np.where(valid, d, np.float32(0.0)).astype(np.float32, copy=False)
        if self.with_depth:
            out["depth_m"] = torch.from_numpy(d)
        out["valid_mask"] = torch.from_numpy(valid.astype(np.float32))
        if self.with_mask:
            lead = (fr["instance_id"] == LEAD_INSTANCE_ID).astype(np.float32)
            counts = _block_reduce(lead, ky, kx, np.add)
            out["lead_mask"] = torch.from_numpy(counts.astype(np.float32) * np.float32(1.0 / (ky * kx)))
        for name in VECTOR_NAMES:
            out[name] = torch.from_numpy(np.ascontiguousarray(fr[name], np.float32))
        out["episode_id"] = torch.tensor(ep["episode_id"], dtype=torch.int64)
        out["start_index"] = torch.tensor(start, dtype=torch.int64)
        out["dt_s"] = torch.tensor(ep["dt_s"], dtype=torch.float32)
        return out


def clip_collate(batch: list[dict]) -> dict:
    """Stack items to ``(B, T, ...)`` tensors (``(B,)`` for the scalars); other values become lists."""
    out = {}
    for key in batch[0]:
        vals = [b[key] for b in batch]
        out[key] = torch.stack(vals) if isinstance(vals[0], torch.Tensor) else vals
    return out


def clip_worker_init(_worker_id: int) -> None:
    """DataLoader ``worker_init_fn``: one OpenCV thread per worker (the workers are the parallelism)."""
    cv2.setNumThreads(1)


def loader_throughput(root, split: str | None = "train", batch_size: int = 4, num_workers: int = 2,
                      max_batches: int = 20, warmup_batches: int = 1, **dataset_kwargs) -> float:
    """Frames per second delivered by a shuffled DataLoader over :class:`ClipDataset` (after warm-up)."""
    ds = ClipDataset(root, split=split, **dataset_kwargs)
    if len(ds) == 0:
        raise ValueError(f"{root}: no clips in split {split!r}")
    loader = DataLoader(ds, batch_size=batch_size, shuffle=True, num_workers=num_workers, collate_fn=clip_collate,
                        worker_init_fn=clip_worker_init if num_workers else None,
                        generator=torch.Generator().manual_seed(0), persistent_workers=False)
    it = iter(loader)
    for _ in range(warmup_batches):
        if next(it, None) is None:
            raise ValueError("not enough clips for one timed batch; lower warmup_batches or batch_size")
    frames, t0 = 0, time.perf_counter()
    for _, batch in zip(range(max_batches), it):
        frames += batch["image"].shape[0] * batch["image"].shape[1]
    elapsed = time.perf_counter() - t0
    del it
    if frames == 0:
        raise ValueError("not enough clips for one timed batch; lower warmup_batches or batch_size")
    return frames / elapsed
