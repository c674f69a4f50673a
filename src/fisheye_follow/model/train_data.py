"""Training samples with their history, batched so that each image is encoded once per clip.

A *clip* is ``M`` consecutive current frames of one episode. For every current frame the sampler of
the config (dynamic spatial sampling by default) picks its N history frames, run over the episode on
the labelled lead positions with realistic noise, in the drifting odometry frame — as at inference,
where the positions are the network's own estimates. One more frame a fixed interval earlier feeds
the velocity head. A clip item holds the *union* of all the frames its samples need, each decoded
and later encoded once, plus for every sample the indices into that union and its labels.

Targets at the feature resolution ``(Hf, Wf)``: depth is the dataset depth at each cell's centre
pixel (the ray the frustum lifts along), as a bin index (-1 = none: outside the lens, sky, out of
range); the lead mask is the fraction of lead pixels in the cell's footprint (soft BCE target;
>= 0.5 is the binary mask used for teacher forcing).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch
from torch.utils.data import Dataset

from ..data.episode_store import EpisodeReader, list_episodes, read_episode_meta
from ..data.schema import LEAD_INSTANCE_ID
from ..errors import FisheyeFollowError
from ..sampling import make_sampler, sample_episode
from ..sim.odometry import relative_pose, transform_points
from .config import Config, frames_back
from .geometry import DepthBins
from .speed_augment import augment_speeds


@dataclass
class _EpisodeIndex:
    path: str
    n: int
    dt_s: float
    history: list[tuple[int, ...]]  # per frame: N history frame ids, oldest first
    velocity_partner: list[int]
    velocity_extra: list[tuple[int, ...]]  # per frame: the frames of ``velocity_extra_s`` (empty without)
    vectors: dict[str, np.ndarray]


def lead_fraction(instance: np.ndarray, feature_size: tuple[int, int]) -> np.ndarray:
    """Full-resolution instance ids ``(H, W)`` -> the share of each feature cell that is lead
    ``(Hf, Wf)`` float32 (area average; ``feature_size`` is ``(Wf, Hf)``): the mask head's target."""
    lead = (instance == LEAD_INSTANCE_ID).astype(np.float32)
    return cv2.resize(lead, tuple(feature_size), interpolation=cv2.INTER_AREA).astype(np.float32)


def lead_xy_odom(odom_pose: np.ndarray, rel_xy: np.ndarray) -> np.ndarray:
    """Lead positions ``(T, 2)`` in the odometry frame from ego-frame positions ``rel_xy`` ``(T, 2)`` and the
    ego's odometry poses ``(T, 3)``."""
    return np.stack([transform_points(tuple(p), q[None])[0] for p, q in zip(odom_pose, rel_xy)])


def noisy_lead_xy_odom(vec: dict, noise_m: float, rng: np.random.Generator, corr_s: float = 0.0,
                       dt_s: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Lead positions ``(T, 2)`` in the odometry frame from the labels plus noise that grows with distance
    (std ``noise_m`` + 3 % of the range), and their range ``(T,)``. ``corr_s`` > 0: the noise is a
    first-order autoregressive process with that correlation time over frames ``dt_s`` apart (the same std),
    so it drifts as the network's own estimate does instead of jumping from frame to frame."""
    rel = vec["lead_pose_ego"][:, :2]
    dist = np.linalg.norm(rel, axis=1)
    unit = rng.normal(0.0, 1.0, rel.shape)
    if corr_s > 0:
        a = float(np.exp(-dt_s / corr_s))
        for k in range(1, len(unit)):
            unit[k] = a * unit[k - 1] + np.sqrt(1.0 - a * a) * unit[k]
    noisy = rel + unit * (noise_m + 0.03 * dist)[:, None]
    return lead_xy_odom(vec["odom_pose"], noisy), np.linalg.norm(noisy, axis=1)


class ClipTrainingSet(Dataset):
    """Items: one clip (see the module docstring). ``split`` picks the episodes of that split."""

    def __init__(self, root, cfg: Config, split: str = "train", seed: int = 0, stride: int | None = None,
                 max_episodes: int | None = None):
        self.cfg = cfg
        m = cfg.model
        self.m_current = cfg.train.clip_current
        self.stride = stride or self.m_current
        paths = [p for p in list_episodes(root) if read_episode_meta(p)["split"] == split]
        if max_episodes is not None:
            paths = paths[:max_episodes]
        if not paths:
            raise FisheyeFollowError(f"{root}: no {split} episodes")
        rng = np.random.default_rng(seed)
        self.episodes: list[_EpisodeIndex] = []
        for p in paths:
            with EpisodeReader(p) as r:
                vec = r.vectors()
                meta = r.meta
            dt = float(meta["dt_s"])
            n = len(vec["t_s"])
            sampler = make_sampler(m.sampler, m.n_history, m.sampler_sigma_m,
                                   frames_back(m.fixed_interval_s, dt, at_least=1))
            lead_xy, dist = noisy_lead_xy_odom(vec, cfg.train.lead_position_noise_m, rng,
                                               cfg.train.lead_position_noise_corr_s, dt)
            hist = [h.frame_ids for h in sample_episode(sampler, lead_xy, dist)]
            k_vel = frames_back(m.velocity_interval_s, dt)  # 0: the current frame itself
            k_extra = [frames_back(s, dt) for s in m.velocity_extra_s]
            self.episodes.append(_EpisodeIndex(str(p), n, dt, hist, [max(0, k - k_vel) for k in range(n)],
                                               [tuple(max(0, k - j) for j in k_extra) for k in range(n)], vec))
        self.items = [(e, k0) for e, ep in enumerate(self.episodes)
                      for k0 in range(0, max(1, ep.n - self.m_current + 1), self.stride)]
        w, h = m.image_size
        self.image_size = (w, h)
        self.bins = DepthBins(m.depth_min_m, m.depth_step_m, m.depth_bins)
        self.stride_px = m.feature_stride
        self.seed = int(seed)
        self.augment_speed = split == "train" and cfg.train.speed_augment_std_mps > 0

    def __len__(self) -> int:
        return len(self.items)

    def _targets(self, depth_m: np.ndarray, instance: np.ndarray):
        """Full-resolution ground truth -> (depth bin (Hf, Wf), lead fraction (Hf, Wf))."""
        w, h = self.image_size
        hf, wf = h // self.stride_px, w // self.stride_px
        H, W = depth_m.shape
        # cell centres in the dataset's pixels (same resize convention as OcamCamera.resized)
        u = ((np.arange(wf) + 0.5) * self.stride_px) * (W / w) - 0.5
        v = ((np.arange(hf) + 0.5) * self.stride_px) * (H / h) - 0.5
        uu = np.clip(np.round(u).astype(int), 0, W - 1)
        vv = np.clip(np.round(v).astype(int), 0, H - 1)
        d = depth_m[vv[:, None], uu[None, :]]
        d = np.where((d > 0) & np.isfinite(d), d, np.nan)
        return d.astype(np.float32), lead_fraction(instance, (wf, hf))

    def __getitem__(self, idx: int) -> dict:
        e, k0 = self.items[idx]
        ep = self.episodes[e]
        current = list(range(k0, min(k0 + self.m_current, ep.n)))
        need = sorted(set(current) | {j for k in current for j in ep.history[k]} |
                      {ep.velocity_partner[k] for k in current} | {j for k in current for j in ep.velocity_extra[k]})
        pos = {j: i for i, j in enumerate(need)}
        with EpisodeReader(ep.path) as r:
            fr = r.frames(need, images=("rgb", "depth_m", "instance_id"))
        w, h = self.image_size
        imgs, depths, masks = [], [], []
        for i in range(len(need)):
            rgb = fr["rgb"][i]
            if rgb.shape[1] != w or rgb.shape[0] != h:
                rgb = cv2.resize(rgb, (w, h), interpolation=cv2.INTER_AREA)
            imgs.append(rgb)
            d, m = self._targets(fr["depth_m"][i], fr["instance_id"][i])
            depths.append(d)
            masks.append(m)
        v = ep.vectors
        n_hist = len(ep.history[current[0]])
        hist_idx = np.array([[pos[j] for j in ep.history[k]] for k in current], np.int64).reshape(len(current), n_hist)
        hist_rel = np.array([[relative_pose(tuple(v["odom_pose"][k]), tuple(v["odom_pose"][j])) for j in ep.history[k]]
                             for k in current], np.float32).reshape(len(current), n_hist, 3)
        vel_idx = np.array([pos[ep.velocity_partner[k]] for k in current], np.int64)
        vel_rel = np.array([relative_pose(tuple(v["odom_pose"][k]), tuple(v["odom_pose"][ep.velocity_partner[k]]))
                            for k in current], np.float32)
        n_extra = len(ep.velocity_extra[current[0]])
        extra_idx = np.array([[pos[j] for j in ep.velocity_extra[k]] for k in current], np.int64).reshape(len(current), n_extra)
        extra_rel = np.array([[relative_pose(tuple(v["odom_pose"][k]), tuple(v["odom_pose"][j])) for j in ep.velocity_extra[k]]
                              for k in current], np.float32).reshape(len(current), n_extra, 3)
        # lead pose labels of every frame of the sample, in its current ego frame (true poses)
        pose_lbl = np.array([[relative_pose(tuple(v["ego_pose_world"][k]), tuple(v["lead_pose_world"][j]))
                              for j in list(ep.history[k]) + [k]] for k in current], np.float32)
        depth_t = torch.from_numpy(np.stack(depths))
        speeds, waypoints = v["odom_speed_mps"][current], v["waypoints_ego"][current]
        if self.augment_speed:  # the same offsets whenever this clip is drawn: deterministic, resumable
            t = self.cfg.train
            speeds, waypoints = augment_speeds(v, current, speeds, waypoints, t.speed_augment_std_mps,
                                               t.speed_augment_prob, np.random.default_rng([self.seed, idx]))
        return {
            "images": torch.from_numpy(np.stack(imgs)).permute(0, 3, 1, 2).contiguous(),  # uint8 (U, 3, H, W)
            "depth_bin": self.bins.index_of(depth_t),  # (U, Hf, Wf) long, -1 none
            "lead_frac": torch.from_numpy(np.stack(masks)),  # (U, Hf, Wf)
            "current_idx": torch.tensor([pos[k] for k in current]),
            "history_idx": torch.from_numpy(hist_idx),
            "history_rel": torch.from_numpy(hist_rel),
            "velocity_idx": torch.from_numpy(vel_idx),
            "velocity_rel": torch.from_numpy(vel_rel),
            "velocity_extra_idx": torch.from_numpy(extra_idx),  # (M, V) the frames of velocity_extra_s
            "velocity_extra_rel": torch.from_numpy(extra_rel),  # (M, V, 3)
            "lead_poses": torch.from_numpy(pose_lbl),  # (M, N + 1, 3)
            "lead_speed": torch.from_numpy(v["lead_speed_mps"][current].astype(np.float32)),
            "ego_motion": torch.from_numpy(np.stack([speeds, v["odom_yaw_rate_radps"][current]], 1).astype(np.float32)),
            "waypoints": torch.from_numpy(np.asarray(waypoints, np.float32)),
            "episode": torch.tensor(e), "frames": torch.tensor(current),
        }


def collate_clips(items: list[dict]) -> dict:
    """Concatenate clips: the union images of all clips in one batch, indices shifted accordingly."""
    out = {"images": [], "depth_bin": [], "lead_frac": [], "current_idx": [], "history_idx": [],
           "velocity_idx": [], "history_rel": [], "velocity_rel": [], "lead_poses": [], "lead_speed": [],
           "waypoints": [], "ego_motion": [], "velocity_extra_idx": [], "velocity_extra_rel": []}
    offset = 0
    for it in items:
        n = it["images"].shape[0]
        for k in ("images", "depth_bin", "lead_frac", "history_rel", "velocity_rel", "lead_poses", "lead_speed",
                  "ego_motion", "waypoints", "velocity_extra_rel"):
            out[k].append(it[k])
        for k in ("current_idx", "history_idx", "velocity_idx", "velocity_extra_idx"):
            out[k].append(it[k] + offset)
        offset += n
    return {k: torch.cat(v, 0) for k, v in out.items()}

