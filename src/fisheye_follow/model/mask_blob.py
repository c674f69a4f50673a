"""Connected blobs of the binarised lead mask.

The mask head keeps the lead's cells and, now and then, a stray group elsewhere in the image (a lit
building face at dusk, a pedestrian beside the road). The lead is the largest 8-connected group; the
engine can lift only that one (``StreamingEngine(lift_blob="largest")``) or the one that continues the
blob lifted the frame before (``"tracked"``: a parked car can outgrow a lead farther ahead), and the
supervisor's camera-geometry range reads only the largest.
"""

from __future__ import annotations

import numpy as np
import torch

EIGHT_CONNECTED = np.ones((3, 3), bool)


def largest_blob(keep: np.ndarray) -> np.ndarray:
    """``(Hf, Wf)`` bool -> the largest 8-connected group of its True cells, ``(Hf, Wf)`` bool (``keep``
    itself when it holds at most one group; the first of equal largest groups in raster order)."""
    from scipy import ndimage

    labels, n = ndimage.label(keep, structure=EIGHT_CONNECTED)
    if n <= 1:
        return keep
    sizes = np.bincount(labels.ravel())[1:]
    return labels == (int(np.argmax(sizes)) + 1)


def keep_largest_blob(keep: torch.Tensor) -> torch.Tensor:
    """``(B, Hf, Wf)`` bool -> the same with only each image's largest blob (:func:`largest_blob`),
    on ``keep``'s device."""
    masks = keep.detach().cpu().numpy()
    out = np.stack([largest_blob(m) for m in masks]) if len(masks) else masks
    return torch.from_numpy(out).to(keep.device)


class TrackedBlob:
    """A keep filter for one stream of frames ``(1, Hf, Wf)`` bool: lift the blob the lead was in the
    frame before, not the largest.

    A parked car beside a narrow passage can fill more cells than a lead farther ahead; the lead's blob is
    the one that overlaps the cells lifted last (grown by ``reach`` cells, the lead moves in the image).
    Of several, the one that overlaps most (then the larger); where none does, or at the start, the
    largest. The last non-empty lifted mask is remembered across frames with an empty mask.
    """

    def __init__(self, reach: int = 2):
        self.reach = reach
        self.reset()

    def reset(self) -> None:
        self.last: np.ndarray | None = None  # (Hf, Wf) bool: the cells lifted last

    def __call__(self, keep: torch.Tensor) -> torch.Tensor:
        if keep.shape[0] != 1:
            raise ValueError(f"TrackedBlob follows one stream: a batch of 1, got {tuple(keep.shape)}")
        mask = keep[0].detach().cpu().numpy()
        out = self._pick(mask)
        if out.any():
            self.last = out
        return torch.from_numpy(out[None]).to(keep.device)

    def _pick(self, mask: np.ndarray) -> np.ndarray:
        from scipy import ndimage

        labels, n = ndimage.label(mask, structure=EIGHT_CONNECTED)
        if n <= 1:
            return mask
        sizes = np.bincount(labels.ravel(), minlength=n + 1)[1:]
        if self.last is not None:
            near = ndimage.binary_dilation(self.last, structure=EIGHT_CONNECTED, iterations=self.reach)
            overlap = np.bincount(labels[near], minlength=n + 1)[1:]
            if overlap.max() > 0:  # most overlap, then the larger blob
                return labels == (int(np.lexsort((-sizes, -overlap))[0]) + 1)
        return labels == (int(np.argmax(sizes)) + 1)


LIFT_BLOB_MODES = ("all", "largest", "tracked")


def make_keep_filter(lift_blob: str):
    """The engine's keep filter for ``lift_blob`` (one of :data:`LIFT_BLOB_MODES`): ``"all"`` (None: every
    kept cell, as trained), ``"largest"`` (:func:`keep_largest_blob`) or ``"tracked"`` (a fresh
    :class:`TrackedBlob`)."""
    if lift_blob not in LIFT_BLOB_MODES:
        raise ValueError(f"lift_blob must be one of {LIFT_BLOB_MODES}, got {lift_blob!r}")
    if lift_blob == "tracked":
        return TrackedBlob()
    return keep_largest_blob if lift_blob == "largest" else None
