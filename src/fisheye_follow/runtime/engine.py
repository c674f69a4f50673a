"""Streaming inference: one camera frame and one odometry reading in, a plan and a command out.

Each frame's image is encoded exactly once. Its BEV feature (masked, so only the lead's cells are
non-zero) is kept *sparse* with the frame in the dynamic-sampling queue, so the history costs a
cache look-up and a warp instead of N more backbone passes. The sampler runs on the network's own
lead estimates, kept in the odometry frame; the estimate of the previous frame stands in for the
current one when the sampler decides (one frame of lag, documented in :mod:`fisheye_follow.sampling`).

Camera and odometry faults are caught here: a dropped frame (time jump), a repeated frame
(same timestamp or identical image), a timestamp going backwards, a black or saturated image, NaN or
infinite odometry. A faulty step never produces a non-finite output: it reports the fault and
returns no plan, and the agent hands over to its safety behaviour.

The two network calls go through a backend: :class:`TorchBackend` (PyTorch, optional autocast) or
:class:`~fisheye_follow.runtime.export.OrtBackend` (the ONNX export on onnxruntime). The cache, the
sampler and the fault handling are the engine's and the same for both.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
import torch

from ..sampling import make_sampler
from ..sim.odometry import relative_pose, transform_points
from ..model.config import frames_back
from ..model.image_input import network_input
from ..model.mask_blob import make_keep_filter
from ..model.network import FollowNet

FRAME_DT_S = 0.05


@dataclass
class EngineOutput:
    """What one step gives. ``waypoints`` is None when the step is faulty (see ``faults``), and always
    for a ``perception_only`` network (no planning head): there ``lead_pose is None`` marks a fault."""

    waypoints: np.ndarray | None  # (K, 2) ego frame
    lead_pose: np.ndarray | None  # (3,) current ego frame
    lead_speed_mps: float | None
    mask_cells: int  # lifted (lead) cells of this frame
    history_ids: tuple[int, ...] = ()
    faults: list[str] = field(default_factory=list)
    keep: np.ndarray | None = None  # (Hf, Wf) bool, the binarised mask, for pictures
    bev: np.ndarray | None = None  # (NX, NY) channel-summed |BEV|, for pictures
    mask_logits: np.ndarray | None = None  # (Hf, Wf) float32, the mask head's logits (``keep`` binarises them)
    velocity_frames: int = 0  # frames back to the oldest the velocity head compared: the engine's
    # ``k_keep`` once that many have been seen, fewer at the start (0: the current frame with itself),
    # where the head, trained on the whole interval, reads the lead's speed that fraction of the truth
    dropped_cells: int = 0  # the mask's cells that lift_blob left out of the BEV (other blobs)


@dataclass
class _Cached:
    idx: torch.Tensor  # (M,) flat BEV cells that are non-zero
    val: torch.Tensor  # (M, C) their features
    odom: tuple[float, float, float]


class TorchBackend:
    """The engine's two network calls on PyTorch (optionally under autocast)."""

    name = "torch"

    def __init__(self, net: FollowNet, device: str | torch.device = "cpu", amp_dtype=None):
        self.net = net.eval().to(device)
        self.cfg = net.cfg
        self.device = torch.device(device)
        self.amp_dtype = amp_dtype

    def _autocast(self):
        return torch.autocast(self.device.type, dtype=self.amp_dtype or torch.float32,
                              enabled=self.amp_dtype is not None)

    def encode(self, image: torch.Tensor, keep_filter=None) -> dict:
        """``image (1, 3, H, W)`` in [0, 1] -> ``bev (1, C, NX, NY)`` float32, ``keep (1, Hf, Wf)`` bool, ...;
        ``keep_filter``: as for :meth:`FollowNet.encode_frame`."""
        with self._autocast():
            enc = self.net.encode_frame(image, keep_filter=keep_filter)
        return {**enc, "bev": enc["bev"].float()}

    def fuse_and_plan(self, bev_current, bev_history, history_rel, bev_velocity, velocity_rel,
                      ego_motion=None, bev_velocity_extra=(), velocity_extra_rel=()) -> dict:
        with self._autocast():
            return self.net.fuse_and_plan(bev_current, bev_history, history_rel, bev_velocity, velocity_rel,
                                          ego_motion, bev_velocity_extra, velocity_extra_rel)


class StreamingEngine:
    """``net``: a :class:`FollowNet` (run on PyTorch) or a backend object with ``cfg``, ``device``,
    ``encode(image, keep_filter=None) -> {bev, mask_logits, keep, dropped_cells}`` and ``fuse_and_plan(...) -> {poses,
    speed[, waypoints]}`` (:class:`TorchBackend`, or :class:`~fisheye_follow.runtime.export.OrtBackend` for
    onnxruntime).

    ``lift_blob``: which of the mask's kept cells are lifted into the BEV. ``"all"``: every one, the network
    as trained. A stray second blob (a lit building face at dusk) is then pooled with the lead and pulls
    the network's lead estimate towards it; ``"largest"`` lifts only the largest 8-connected blob,
    ``"tracked"`` the blob that continues the one lifted the frame before
    (:class:`~fisheye_follow.model.mask_blob.TrackedBlob`).
    """

    def __init__(self, net, device: str | torch.device = "cpu", amp_dtype=None,
                 lost_after_s: float = 0.5, lift_blob: str = "all"):
        self.backend = TorchBackend(net, device, amp_dtype) if isinstance(net, torch.nn.Module) else net
        self.net = getattr(self.backend, "net", None)  # the PyTorch network, when there is one
        self.device = torch.device(self.backend.device)
        self.amp_dtype = getattr(self.backend, "amp_dtype", None)
        self.cfg = m = self.backend.cfg
        self.k_velocity = frames_back(m.velocity_interval_s, FRAME_DT_S)
        self.k_velocity_extra = [frames_back(s, FRAME_DT_S) for s in m.velocity_extra_s]
        self.k_keep = max([self.k_velocity, *self.k_velocity_extra])  # frames the velocity head reaches back
        self.sampler = make_sampler(m.sampler, m.n_history, m.sampler_sigma_m,
                                    frames_back(m.fixed_interval_s, FRAME_DT_S, at_least=1))
        self.lost_after_s = lost_after_s
        self.keep_filter = make_keep_filter(lift_blob)
        self.reset()

    def reset(self) -> None:
        self.sampler.reset()
        if hasattr(self.keep_filter, "reset"):
            self.keep_filter.reset()
        self.cache: OrderedDict[int, _Cached] = OrderedDict()
        self.frame_id = -1
        self.last_t: float | None = None
        self.last_image_sum: int | None = None
        self.lead_xy_odom: np.ndarray | None = None
        self.lead_distance = 8.0
        self.last_good_t: float | None = None

    # ------------------------------------------------------------------ checks
    def _faults(self, image: np.ndarray, t_s: float, odom_pose) -> list[str]:
        f = []
        if image is None or image.ndim != 3 or image.shape[2] != 3:
            return ["bad image"]
        if not all(math.isfinite(float(v)) for v in odom_pose):
            f.append("odometry not finite")
        if not math.isfinite(t_s):
            f.append("timestamp not finite")
        elif self.last_t is not None:
            dt = t_s - self.last_t
            if dt <= 0:
                f.append("timestamp not increasing (repeated or late frame)")
            elif dt > 2.5 * FRAME_DT_S:
                f.append(f"frame gap {dt:.2f} s (dropped frames)")
        mean = float(image.mean())
        if mean < 3.0:
            f.append("image black")
        elif mean > 250.0:
            f.append("image saturated")
        return f

    # ------------------------------------------------------------------ one step
    @torch.no_grad()
    def step(self, image: np.ndarray, t_s: float, odom_pose, ego_motion=(0.0, 0.0)) -> EngineOutput:
        """``image (H, W, 3)`` uint8 RGB at any size (resized to the network's), ``odom_pose`` the
        odometry pose (x, y, yaw) at the frame's time, ``ego_motion`` its speed (m/s) and yaw rate
        (rad/s), which the planner of a ``planner_ego_motion`` network reads."""
        faults = self._faults(image, t_s, tuple(odom_pose) + tuple(ego_motion))
        hard = [x for x in faults if not x.startswith("frame gap")]
        if hard:
            return EngineOutput(None, None, None, 0, faults=faults)
        self.last_t = t_s
        self.frame_id += 1
        fid = self.frame_id
        odom = tuple(float(v) for v in odom_pose)
        enc = self.backend.encode(network_input(image, self.cfg.image_size, self.device), self.keep_filter)
        bev = enc["bev"][0]  # (C, NX, NY)
        self._store(fid, bev, odom)
        # history from the queue, on the last estimate of the lead (one frame of lag)
        lead_xy = self.lead_xy_odom if self.lead_xy_odom is not None else np.array([odom[0] + 8.0, odom[1]])
        hist = self.sampler.update(fid, lead_xy, self.lead_distance)
        ids = tuple(i if i in self.cache else fid for i in hist.frame_ids)
        vel_id, *extra_ids = [self._past_id(fid, k) for k in (self.k_velocity, *self.k_velocity_extra)]
        dense = lambda i: self._dense(i, bev)  # noqa: E731
        rel = lambda i: torch.tensor([relative_pose(odom, self.cache[i].odom)], dtype=torch.float32,  # noqa: E731
                                     device=self.device)
        motion = torch.tensor([[float(v) for v in ego_motion]], dtype=torch.float32, device=self.device)
        out = self.backend.fuse_and_plan(bev[None], [dense(i) for i in ids], [rel(i) for i in ids], dense(vel_id),
                                         rel(vel_id), motion if self.cfg.planner_ego_motion else None,
                                         [dense(i) for i in extra_ids], [rel(i) for i in extra_ids])
        pose = out["poses"][0, -1].float().cpu().numpy()
        wps = out["waypoints"][0].float().cpu().numpy() if "waypoints" in out else None
        speed = float(out["speed"][0])
        keep = enc["keep"][0].cpu().numpy()
        logits = enc["mask_logits"][0].float().cpu().numpy()
        if not (np.isfinite(pose).all() and (wps is None or np.isfinite(wps).all()) and math.isfinite(speed)):
            return EngineOutput(None, None, None, int(keep.sum()), ids, faults + ["network output not finite"], keep)
        self.lead_xy_odom = transform_points(odom, pose[None, :2])[0]
        self.lead_distance = float(np.hypot(pose[0], pose[1]))
        self._evict(ids, vel_id)
        return EngineOutput(wps, pose, speed, int(keep.sum()), ids, faults, keep,
                            bev.abs().sum(0).cpu().numpy(), logits, fid - min([vel_id, *extra_ids]),
                            int(enc["dropped_cells"][0]))

    # ------------------------------------------------------------------ the cache
    def _past_id(self, fid: int, k: int) -> int:
        """The cached frame ``k`` frames before ``fid`` (the oldest kept one early on; ``fid`` itself if gone)."""
        i = max(fid - k, min(self.cache))
        return i if i in self.cache else fid

    def _store(self, fid: int, bev: torch.Tensor, odom) -> None:
        c = bev.shape[0]
        flat = bev.reshape(c, -1)
        idx = torch.nonzero(flat.abs().sum(0) > 0)[:, 0]
        self.cache[fid] = _Cached(idx, flat[:, idx].T.contiguous(), odom)

    def _dense(self, fid: int, like: torch.Tensor) -> torch.Tensor:
        e = self.cache[fid]
        c = like.shape[0]
        flat = like.new_zeros(c, like.shape[1] * like.shape[2])
        flat[:, e.idx] = e.val.T.float()
        return flat.view(1, c, like.shape[1], like.shape[2])

    def _evict(self, used_ids, vel_id) -> None:
        """Keep what the sampler may still return and the frames the velocity head will need."""
        keep = {q.frame_id for q in getattr(self.sampler, "queue", [])} | set(used_ids) | {vel_id}
        newest = self.frame_id
        keep |= set(range(newest - self.k_keep, newest + 1))
        for fid in [f for f in self.cache if f not in keep]:
            del self.cache[fid]

    @property
    def cache_bytes(self) -> int:
        return sum(e.idx.numel() * 8 + e.val.numel() * e.val.element_size() for e in self.cache.values())
