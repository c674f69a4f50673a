"""The checkpoint that ships inside the package: fp16 weights of ``runs/full10`` (session 14's DAgger
round on the whole-network fine-tune ``configs/full_finetune_9.yaml``), released with the supervisor
settings it is measured with (``configs/supervisor/standstill_hold.yaml`` since session 23; the same
weights were released with ``whole_margin.yaml`` in session 22, ``gap_feedback.yaml`` in session 21,
``trail_hold.yaml`` in session 20, ``trail_steer.yaml`` in session 19, ``gap_law.yaml`` in sessions
17-18 and ``full10.yaml`` in session 16).

How it was made, from nothing: ``docs/reproduce.md``. The first shipped network (stage 1
``configs/cpu.yaml`` and stage 2 ``configs/cpu_planner_aug.yaml`` on ``data/ds_v1``) is kept as
``weights/follownet_cpu_v1.pt`` in the repository: the fine-tunes start from it.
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
