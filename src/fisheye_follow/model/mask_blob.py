"""Connected blobs of the binarised lead mask.

The mask head keeps the lead's cells and, now and then, a stray group elsewhere in the image (a lit
building face at dusk, a pedestrian beside the road). The lead is the largest 8-connected group; the
engine can lift only that one (``StreamingEngine(lift_largest_blob=True)``), and the supervisor's
camera-geometry range reads only that one.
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
