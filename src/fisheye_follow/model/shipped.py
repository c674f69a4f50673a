"""The checkpoint that ships inside the package (fp16 weights of the ``configs/cpu.yaml`` run).

How it was made, from nothing (README, "Reproduce"): generate ``data/ds_v1``, train
``configs/cpu.yaml`` on it, then ``fisheye-follow release --checkpoint runs/cpu_v1/checkpoint.pt``.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import FisheyeFollowError

SHIPPED_CHECKPOINT = Path(__file__).resolve().parent / "data" / "follownet_cpu.pt"


def shipped_checkpoint() -> Path:
    """Path of the shipped checkpoint; a clear error when this installation lacks it."""
    if not SHIPPED_CHECKPOINT.is_file():
        raise FisheyeFollowError(f"{SHIPPED_CHECKPOINT}: the shipped checkpoint is missing from this installation; "
                                 "pass --checkpoint or reinstall the package")
    return SHIPPED_CHECKPOINT
