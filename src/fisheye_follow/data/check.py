"""``check_dataset``: read every byte of every episode and say which episodes are broken and why.

Per episode (:func:`check_episode`):

1. the file opens as HDF5 (a truncated or overwritten file does not);
2. :func:`~.episode_store.structure_problems`: format and schema version, ``complete`` attribute,
   every dataset present with its dtype and shape (one N, H, W for all), metadata JSON, episode id
   equal to the file name's, vectors free of NaN/inf (waypoints included), timestamps strictly
   increasing with the constant step ``dt_s`` (missing frames are named);
3. every image chunk is read, so HDF5 verifies its Fletcher-32 checksum; each frame's CRC32 over
   its JPEG, depth, instance and class bytes is compared with ``frame_crc32``; the JPEG decodes to
   H x W x 3; classes are < 8; ``lead_visible_px`` equals the number of ``instance_id == 1`` pixels.

Reasons are strings ``"code: detail"`` with the codes ``unreadable``, ``format``, ``schema_version``,
``incomplete``, ``metadata``, ``episode_id``, ``missing``, ``shape``, ``dtype``, ``non_finite``,
``timestamps``, ``checksum`` (Fletcher-32), ``crc32``, ``jpeg``, ``values``.

Command line: ``python -m fisheye_follow.data.check DIR`` (exit status 1 when something is broken).
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .episode_store import (MANIFEST_NAME, TMP_SUFFIX, _open_h5, decode_jpeg, episodes_dir, frame_crc32,
                            list_episodes, read_manifest, structure_problems)
from .schema import CLASS_NAMES, LEAD_INSTANCE_ID, BrokenEpisodeError

__all__ = ["BrokenEpisodeError", "CheckReport", "check_dataset", "check_episode"]

_MAX_FRAMES_LISTED = 5


@dataclass
class CheckReport:
    """What :func:`check_dataset` found. ``broken`` maps file names to their reasons."""

    root: Path
    episodes_checked: int = 0
    frames_checked: int = 0
    broken: dict[str, list[str]] = field(default_factory=dict)
    partial_files: list[str] = field(default_factory=list)  # leftover .tmp files (not episodes)
    dataset_problems: list[str] = field(default_factory=list)  # e.g. a manifest that disagrees

    @property
    def ok(self) -> bool:
        return not self.broken and not self.dataset_problems

    def reasons(self, name: str) -> list[str]:
        return self.broken.get(Path(name).name, [])

    def format(self) -> str:
        lines = [f"{self.root}: {self.episodes_checked} episodes, {self.frames_checked} frames checked: "
                 + ("OK" if self.ok else f"{len(self.broken)} broken episode(s)")]
        for name, reasons in sorted(self.broken.items()):
            lines.append(f"  {name}:")
            lines += [f"    - {r}" for r in reasons]
        lines += [f"  dataset: {p}" for p in self.dataset_problems]
        if self.partial_files:
            lines.append(f"  note: {len(self.partial_files)} unfinished write(s) (*.tmp, ignored; remove them "
                         f"with clean_partial): " + ", ".join(self.partial_files[:5]))
        return "\n".join(lines)

    __str__ = format


def _frames_text(frames: list[int], n: int) -> str:
    shown = ", ".join(str(i) for i in frames[:_MAX_FRAMES_LISTED])
    return shown + (f", ... ({len(frames)} of {n} frames)" if len(frames) > _MAX_FRAMES_LISTED else "")


def check_episode(path, deep: bool = True) -> tuple[list[str], int]:
    """``(reasons, n_frames)`` for one episode file; no reasons means it is sound.

    ``deep=False`` stops after the cheap structural checks (what the loader runs at first open).
    """
    path = Path(path)
    try:
        f = _open_h5(path)
    except OSError as exc:
        return [f"unreadable: cannot open as HDF5 ({exc}); the file is truncated, overwritten or not an episode"], 0
    with f:
        reasons = structure_problems(f, path)
        try:
            n, h, w = (int(f.attrs[k]) for k in ("n_frames", "height", "width"))
        except (KeyError, TypeError, ValueError):
            return reasons, 0
        if not deep or any(r.split(":")[0] in ("schema_version", "format") for r in reasons):
            return reasons, n
        img = f["images"] if "images" in f else {}
        names = ("rgb_jpeg", "depth_cm", "instance_id", "cls")
        if not all(k in img for k in names) or any(img[k].shape[:1] != (n,) for k in names):
            return reasons, n  # already reported as missing / shape
        try:
            crcs = img["frame_crc32"][()] if "frame_crc32" in img and img["frame_crc32"].shape == (n,) else None
        except OSError as exc:
            reasons.append(f"checksum: images/frame_crc32: {exc}")
            crcs = None
        try:
            visible = f["vectors"]["lead_visible_px"][()]
            visible = visible if visible.shape == (n,) else None
        except (KeyError, OSError):
            visible = None
        bad: dict[str, list[int]] = {}
        first_msg: dict[str, str] = {}
        shaped = all(img[k].shape == (n, h, w) for k in names[1:])
        for i in range(n):
            raw = {}
            for k in names:
                if k != "rgb_jpeg" and not shaped:
                    continue
                try:
                    raw[k] = img[k][i]
                except OSError as exc:  # HDF5 verifies the chunk's Fletcher-32 on read
                    key = f"checksum: images/{k}"
                    bad.setdefault(key, []).append(i)
                    first_msg.setdefault(key, str(exc))
            if len(raw) == len(names) and crcs is not None:
                if frame_crc32(raw["rgb_jpeg"], raw["depth_cm"], raw["instance_id"], raw["cls"]) != int(crcs[i]):
                    bad.setdefault("crc32", []).append(i)
            if "rgb_jpeg" in raw:
                im = decode_jpeg(raw["rgb_jpeg"]) if len(raw["rgb_jpeg"]) else None
                if im is None or im.shape != (h, w, 3):
                    bad.setdefault("jpeg", []).append(i)
            if "cls" in raw and int(raw["cls"].max(initial=0)) >= len(CLASS_NAMES):
                bad.setdefault("values: cls", []).append(i)
            if "instance_id" in raw and visible is not None:
                if int(np.count_nonzero(raw["instance_id"] == LEAD_INSTANCE_ID)) != int(visible[i]):
                    bad.setdefault("values: lead_visible_px", []).append(i)
        explain = {
            "crc32": "frame_crc32 does not match the stored bytes at frame(s) {}",
            "jpeg": "rgb_jpeg does not decode to an {h}x{w}x3 image at frame(s) {}",
            "values: cls": "class values >= 8 at frame(s) {}",
            "values: lead_visible_px": "lead_visible_px differs from the count of instance_id == 1 pixels at frame(s) {}",
        }
        for key, frames in bad.items():
            text = _frames_text(frames, n)
            if key.startswith("checksum"):
                reasons.append(f"{key}: Fletcher-32 checksum error reading frame(s) {text} ({first_msg[key]})")
            else:
                code = key.split(":")[0]
                reasons.append(f"{code}: " + explain[key].format(text, h=h, w=w))
    return reasons, n


def _check_one(path):
    return Path(path).name, *check_episode(path)


def check_dataset(root, workers: int = 1) -> CheckReport:
    """Check every episode of ``root`` (reading all of it) and the manifest if there is one."""
    root = Path(root)
    report = CheckReport(root)
    paths = list_episodes(root)
    if workers > 1 and len(paths) > 1:
        with ProcessPoolExecutor(workers) as pool:
            results = list(pool.map(_check_one, paths, chunksize=4))
    else:
        results = [_check_one(p) for p in paths]
    for name, reasons, n in results:
        report.episodes_checked += 1
        report.frames_checked += n
        if reasons:
            report.broken[name] = reasons
    for d in (root, episodes_dir(root)):
        if d.is_dir():
            report.partial_files += sorted(p.name for p in d.iterdir() if p.name.endswith(TMP_SUFFIX))
    if (root / MANIFEST_NAME).is_file():
        try:
            listed = {e["file"] for e in read_manifest(root)["episodes"]}
            present = {p.name for p in paths}
            if listed != present:
                report.dataset_problems.append(
                    f"manifest: {MANIFEST_NAME} lists {len(listed)} episodes, the folder holds {len(present)} "
                    f"({len(present - listed)} not in the manifest, {len(listed - present)} missing); "
                    f"rewrite it with write_manifest")
        except (ValueError, KeyError, TypeError) as exc:
            report.dataset_problems.append(f"manifest: {MANIFEST_NAME} does not read ({exc})")
    return report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fisheye_follow.data.check", description=__doc__.splitlines()[0])
    ap.add_argument("root", help="dataset folder (holds episodes/ and dataset.json)")
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args(argv)
    report = check_dataset(args.root, workers=args.workers)
    print(report.format())
    return 0 if report.ok else 1


if __name__ == "__main__":
    sys.exit(main())
