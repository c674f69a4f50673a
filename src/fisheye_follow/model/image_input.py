"""Camera images as the network takes them: uint8 RGB at any size -> float (B, 3, h, w) in [0, 1]."""

from __future__ import annotations

import cv2
import numpy as np
import torch


def network_input(images: np.ndarray, size_wh: tuple[int, int], device="cpu") -> torch.Tensor:
    """``images`` ``(H, W, 3)`` or ``(B, H, W, 3)`` uint8 RGB, resized (area) to ``size_wh`` where they
    differ, moved to ``device`` as uint8 (a quarter of the bytes), then ``(B, 3, h, w)`` float / 255."""
    batch = np.asarray(images)
    batch = batch[None] if batch.ndim == 3 else batch
    w, h = size_wh
    if batch.shape[1:3] != (h, w):
        batch = np.stack([cv2.resize(im, (w, h), interpolation=cv2.INTER_AREA) for im in batch])
    return torch.from_numpy(np.ascontiguousarray(batch)).to(device).permute(0, 3, 1, 2).float() / 255.0
