"""The checkpoint that ships inside the package (since session 42): the fp16 weights of ``runs/pose2``,
session 42's refit of the lead-pose head of the file shipped before it on the states the streaming engine
computes (``fisheye-follow fit-pose-head --history engine``: the head refitted on the frozen network's GRU
states, the history picked on the network's own estimates; every other weight is that file's, bit for
bit), released with ``configs/supervisor/engine_history.yaml`` (``pose_refit.yaml`` with the gap calibrated
again for the new head). The file shipped in session 41, ``weights/follownet_pose1.pt``, is the fp16
weights of ``runs/pose1``, the first refit of that head (the history picked on the noisy labels, as in
training), released with ``pose_refit.yaml``. The file shipped in sessions 35-40,
``weights/follownet_vel8.pt``, is the fp16 weights of ``runs/vel8``, session 34's refit of the velocity
head of full13 (``fisheye-follow fit-velocity-head``: the head reads the frames 0.1-0.8 s back besides
the one 0.5 s back), released with ``configs/supervisor/vel_head.yaml`` in session 35,
``trail_smooth.yaml`` in sessions 37-39 and ``tracked_blob.yaml`` in session 40, the same weights bit
for bit.

How it was made, from nothing: ``docs/reproduce.md``. The networks shipped before it are kept in the
repository: ``weights/follownet_cpu_v1.pt`` (sessions 5-15; stage 1 ``configs/cpu.yaml`` and stage 2
``configs/cpu_planner_aug.yaml`` on ``data/ds_v1``), where the whole-network fine-tunes start,
``weights/follownet_full10.pt`` (sessions 16-25, the fp16 weights of ``runs/full10`` with
``standstill_hold.yaml``), where full13 starts, and ``weights/follownet_full13.pt`` (sessions 26-34,
the fp16 weights of ``runs/full13``, sessions 24-25's DAgger round on full10; released last, in session
32, with ``near_range_rate.yaml``), whose velocity head runs/vel8 refits, ``weights/follownet_vel8.pt``,
whose pose head runs/pose1 refits, and ``weights/follownet_pose1.pt``, whose pose head runs/pose2 refits."""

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
