"""Choosing the history frames: dynamic spatial sampling (the paper's Algorithm 1) and alternatives.

Dynamic spatial sampling keeps a queue of frames, enqueued each time the lead has travelled another
``sigma`` metres, and trimmed so that the stretch of the lead's path the queue spans is no longer
than the current ego-lead distance: the history then shows the lead on the very path the ego still
has to drive. From the queue, N frames are taken evenly spaced in the lead's travelled distance.
When the lead stands still nothing is enqueued, so the history keeps showing where it came from —
the case fixed-interval sampling gets wrong (all its frames look the same).

Deviations from the printed algorithm, implementing its intent:

1. The enqueue test uses the *accumulated* distance ``Delta S`` (the printed line tests the
   per-frame step ``S_k``, which at 20 Hz and city speeds never reaches ``sigma``); after an enqueue
   ``Delta S`` keeps its remainder beyond ``sigma`` (``Delta S -= sigma``, capped below ``sigma``) so
   spacing does not drift with the frame rate.
2. The queue span is the lead distance between the oldest and the newest queued frame (measured,
   not ``|Q| * sigma``, which over-counts after long steps), and it is trimmed *before* sampling.
3. Sampling picks, for ``i = 1..N``, the queued frame whose lead distance is nearest to
   ``s_now - i * D / (N + 1)`` (the printed index arithmetic ``floor(i * floor(tau / sigma))`` can
   select index 0 repeatedly or run past the queue). Frames are returned oldest first.
4. Fewer than N queued frames (start of an episode, lead closer than ``sigma``): all queued frames
   are used, the oldest repeated in front, and, if the queue is empty, the current frame is used, so the network always gets N frames; ``SampledHistory.n_distinct`` says how many are real.
5. Distances are along the lead's own path in an odometry frame (positions ``(x, y)``, reversing
   counts as travel too, since the norm of each step is added).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class SampledHistory:
    """The frames chosen for one step: ids (oldest first, length N) and how many are distinct."""

    frame_ids: tuple[int, ...]
    n_distinct: int


@dataclass
class _Queued:
    frame_id: int
    lead_s: float  # lead's travelled distance when the frame was taken


class DynamicSpatialSampler:
    """Algorithm 1 (see the module docstring for the deviations)."""

    def __init__(self, n_frames: int = 3, sigma_m: float = 1.0, max_queue: int = 512):
        if n_frames < 1 or sigma_m <= 0:
            raise ValueError("need n_frames >= 1 and sigma_m > 0")
        self.n, self.sigma, self.max_queue = int(n_frames), float(sigma_m), int(max_queue)
        self.reset()

    def reset(self) -> None:
        self.queue: deque[_Queued] = deque()
        self.acc = 0.0  # Delta S
        self.lead_s = 0.0  # total distance the lead travelled
        self.last_xy: np.ndarray | None = None

    def update(self, frame_id: int, lead_xy_odom, ego_lead_distance_m: float) -> SampledHistory:
        """Take the new frame ``frame_id`` with the lead at ``lead_xy_odom`` (odometry frame) and the
        current ego-lead distance; return the history frames for this step (the new frame excluded)."""
        xy = np.asarray(lead_xy_odom, np.float64)[:2]
        if self.last_xy is None:
            step = 0.0
        else:
            step = float(np.hypot(*(xy - self.last_xy)))
            if not math.isfinite(step):
                step = 0.0
        self.last_xy = xy
        self.lead_s += step
        self.acc += step
        # sample from the queue as it stands (frames older than this one), then maybe enqueue this one
        self._trim(ego_lead_distance_m)
        history = self._sample(frame_id, ego_lead_distance_m)
        if self.acc >= self.sigma or not self.queue:
            self.queue.append(_Queued(frame_id, self.lead_s))
            self.acc = min(self.acc - self.sigma, self.sigma) if self.acc >= self.sigma else 0.0
            if len(self.queue) > self.max_queue:
                self.queue.popleft()
        return history

    def _trim(self, distance_m: float) -> None:
        # keep the span (lead distance from the oldest queued frame to now) within the ego-lead distance
        while len(self.queue) > 1 and self.lead_s - self.queue[0].lead_s > max(distance_m, 0.0):
            self.queue.popleft()

    def _sample(self, current_id: int, distance_m: float) -> SampledHistory:
        if not self.queue:
            return SampledHistory((current_id,) * self.n, 0)
        s = np.array([q.lead_s for q in self.queue])
        ids = [q.frame_id for q in self.queue]
        if len(ids) < self.n:  # all of them, the oldest repeated in front
            chosen = tuple([ids[0]] * (self.n - len(ids)) + ids)
            return SampledHistory(chosen, len(ids))
        tau = max(distance_m, 0.0) / (self.n + 1)
        targets = self.lead_s - tau * np.arange(self.n, 0, -1)  # oldest first
        picks = [int(np.argmin(np.abs(s - t))) for t in targets]
        # keep them distinct where the queue allows, still ordered oldest first
        if len(ids) >= self.n:
            for i in range(1, self.n):
                if picks[i] <= picks[i - 1]:
                    picks[i] = picks[i - 1] + 1
            over = picks[-1] - (len(ids) - 1)
            if over > 0:
                picks = [max(p - over, 0) for p in picks]
                for i in range(self.n - 2, -1, -1):
                    if picks[i] >= picks[i + 1]:
                        picks[i] = picks[i + 1] - 1
        chosen = tuple(ids[p] for p in picks)
        return SampledHistory(chosen, len(set(chosen)))


class FixedIntervalSampler:
    """History frames at fixed time offsets: ``t - k * interval`` for k = N..1 (oldest first)."""

    def __init__(self, n_frames: int = 3, interval_frames: int = 5):
        self.n, self.k = int(n_frames), int(interval_frames)
        self.reset()

    def reset(self) -> None:
        self.first_id: int | None = None

    def update(self, frame_id: int, lead_xy_odom=None, ego_lead_distance_m: float = 0.0) -> SampledHistory:
        if self.first_id is None:
            self.first_id = frame_id
        ids = tuple(max(self.first_id, frame_id - j * self.k) for j in range(self.n, 0, -1))
        return SampledHistory(ids, len(set(ids) - {frame_id}))


class SingleFrameSampler:
    """No history: the ablation that sees only the current frame."""

    n = 0

    def reset(self) -> None:
        pass

    def update(self, frame_id: int, lead_xy_odom=None, ego_lead_distance_m: float = 0.0) -> SampledHistory:
        return SampledHistory((), 0)


def make_sampler(kind: str, n_frames: int = 3, sigma_m: float = 1.0, interval_frames: int = 5):
    """``kind`` in {"dynamic", "fixed", "single"}."""
    if kind == "dynamic":
        return DynamicSpatialSampler(n_frames, sigma_m)
    if kind == "fixed":
        return FixedIntervalSampler(n_frames, interval_frames)
    if kind == "single":
        return SingleFrameSampler()
    raise ValueError(f"unknown sampler {kind!r}: expected dynamic, fixed or single")


def sample_episode(sampler, lead_xy_odom: np.ndarray, ego_lead_distance_m: np.ndarray) -> list[SampledHistory]:
    """Run a sampler over a whole recorded episode (frame ids 0..T-1); one history per frame."""
    sampler.reset()
    return [sampler.update(k, lead_xy_odom[k], float(ego_lead_distance_m[k])) for k in range(len(lead_xy_odom))]
