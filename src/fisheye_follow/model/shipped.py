"""The checkpoint that ships inside the package: fp16 weights of ``runs/full13`` (sessions 24-25's
DAgger round on the network shipped before it, ``configs/full_finetune_13.yaml``), released in
session 26 with the supervisor settings it is measured with (``configs/supervisor/trail_gate.yaml``:
its gap calibration and the gate on the lead's trail over ``standstill_hold.yaml``), and again in
session 28, the weights bit for bit, with ``configs/supervisor/pull_away.yaml`` (``trail_gate.yaml``
and the pull-away aids), in session 31 with ``configs/supervisor/comfort_release.yaml`` (those and
the comfort limit on the command, whose rules' brakes are released faster), and in session 32 with
``configs/supervisor/near_range_rate.yaml`` (those, with the geometric range's rate fitted only to
near readings).

How it was made, from nothing: ``docs/reproduce.md``. The two networks shipped before it are kept in
the repository: ``weights/follownet_cpu_v1.pt`` (sessions 5-15; stage 1 ``configs/cpu.yaml`` and
stage 2 ``configs/cpu_planner_aug.yaml`` on ``data/ds_v1``), where the whole-network fine-tunes
start, and ``weights/follownet_full10.pt`` (sessions 16-25, the fp16 weights of ``runs/full10``
with ``standstill_hold.yaml``), where full13 starts."""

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
