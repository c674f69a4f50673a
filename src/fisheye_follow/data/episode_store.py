"""One HDF5 file per episode: atomic writes, validated lazy reads, the split rule and the manifest.

Layout of ``DIR/episodes/episode_{id:06d}.h5`` (schema version :data:`~.schema.SCHEMA_VERSION`)::

    /                      attrs: format, schema_version, episode_id, scenario, seed, split, dt_s,
                                  generator_version, n_frames, height, width, created_unix,
                                  complete (written last)
    /meta/{tags,conditions,spec,camera}   uint8 (L,)    UTF-8 JSON text, fletcher32
    /images/rgb_jpeg       vlen uint8 (N,)               JPEG bytes per frame (HDF5 allows no filter
                                                         on vlen data: covered by frame_crc32)
    /images/depth_cm       uint16 (N, H, W)              chunk (1, H, W), gzip 4 + shuffle + fletcher32
    /images/instance_id    uint16 (N, H, W)              idem
    /images/cls            uint8  (N, H, W)              idem
    /images/frame_crc32    uint32 (N,)                   CRC32 of jpeg + depth + instance + cls bytes
    /vectors/<name>        float64/float32/int32 (N, ...)  one chunk, fletcher32

A file exists under its final name only when it is complete: it is written as ``.h5.tmp``,
flushed, fsynced, closed and then renamed with :func:`os.replace`.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import time
import zlib
from pathlib import Path

import cv2
import h5py
import numpy as np

from .schema import (DEPTH_MAX_M, DEPTH_OUTSIDE, DEPTH_SCALE_M, DEPTH_SKY, FORMAT_NAME, JPEG_QUALITY,
                     SCHEMA_VERSION, VECTOR_FIELDS, VECTOR_NAMES, BrokenEpisodeError, EpisodeRecord,
                     timestamp_problems, to_json)

EPISODES_DIR = "episodes"
MANIFEST_NAME = "dataset.json"
TMP_SUFFIX = ".tmp"
_NAME_RE = re.compile(r"^episode_(\d{6,})\.h5$")
META_JSON = ("tags", "conditions", "spec", "camera")
STORED_IMAGES = {  # dataset name -> (stored dtype, record field)
    "depth_cm": (np.uint16, "depth_m"),
    "instance_id": (np.uint16, "instance_id"),
    "cls": (np.uint8, "cls"),
}
_IMAGE_FILTERS = dict(compression="gzip", compression_opts=4, shuffle=True, fletcher32=True)


# ---------------------------------------------------------------------------------------------- paths
def episodes_dir(root) -> Path:
    return Path(root) / EPISODES_DIR


def episode_path(root, episode_id: int) -> Path:
    return episodes_dir(root) / f"episode_{int(episode_id):06d}.h5"


def episode_id_of(path) -> int | None:
    """The id in an episode file's name, or None if the name is not an episode's."""
    m = _NAME_RE.match(Path(path).name)
    return int(m.group(1)) if m else None


def list_episodes(root) -> list[Path]:
    """Complete episode files under ``root`` (``.tmp`` leftovers ignored), sorted by episode id."""
    d = episodes_dir(root)
    if not d.is_dir():
        return []
    found = [(episode_id_of(p), p) for p in d.iterdir() if p.is_file() and episode_id_of(p) is not None]
    return [p for _, p in sorted(found)]


def link_episodes(src_root, dst_root) -> tuple[int, int]:
    """Symlink every complete episode of the dataset ``src_root`` into ``dst_root`` (absolute
    links, same file names), so a new dataset can hold an old one plus new episodes without a
    copy. Returns (linked now, already there). An episode id that ``dst_root`` already holds as
    another file is an error: the two datasets' ids overlap (``generate --first-episode``)."""
    src_eps = list_episodes(src_root)
    if not src_eps:
        raise FileNotFoundError(f"{src_root}: no episodes to include (not a dataset directory?)")
    d = episodes_dir(dst_root)
    d.mkdir(parents=True, exist_ok=True)
    linked = present = 0
    for p in src_eps:
        target = p.resolve()
        dst = d / p.name
        if dst.exists() or dst.is_symlink():
            if dst.resolve() == target:
                present += 1
                continue
            raise FileExistsError(f"{dst} exists and is not {target}: episode ids of {src_root} and {dst_root} overlap")
        dst.symlink_to(target)
        linked += 1
    return linked, present


def episode_exists(root, episode_id: int) -> bool:
    """True when the episode's final file exists (it is then complete: writes are atomic)."""
    return episode_path(root, episode_id).is_file()


def clean_partial(root, min_age_s: float = 0.0) -> list[str]:
    """Remove leftover ``*.tmp`` files of interrupted writes; returns their names.

    Call it when no writer is running (e.g. when the generator starts), or give ``min_age_s`` so
    that files a running writer touched recently are kept.
    """
    removed = []
    now = time.time()
    for d in (Path(root), episodes_dir(root)):
        if not d.is_dir():
            continue
        for p in sorted(d.iterdir()):
            if p.is_file() and p.name.endswith(TMP_SUFFIX):
                try:
                    if now - p.stat().st_mtime < min_age_s:
                        continue
                    p.unlink()
                    removed.append(p.name)
                except FileNotFoundError:  # removed by someone else meanwhile
                    pass
    return removed


# ---------------------------------------------------------------------------------------------- split
def split_for(episode_id: int, test_fraction: float = 0.1333, salt: str = "fisheye-follow") -> str:
    """``"train"`` or ``"test"`` for a whole episode, from a salted SHA-256 of its id.

    Deterministic across machines, processes and Python versions (no ``hash()``), independent of
    how many episodes exist or in which order they are generated, so an episode never changes split.
    """
    if not 0.0 <= test_fraction <= 1.0:
        raise ValueError("test_fraction must lie in [0, 1]")
    digest = hashlib.sha256(f"{salt}:{int(episode_id)}".encode()).digest()
    u = int.from_bytes(digest[:8], "big") / 2.0**64
    return "test" if u < test_fraction else "train"


# ---------------------------------------------------------------------------------------------- encoding
def encode_depth_cm(depth_m: np.ndarray) -> np.ndarray:
    """float32 metres (inf sky, 0 outside) -> uint16 cm (0 outside, 65535 sky or > 655.34 m)."""
    d = np.asarray(depth_m, np.float64)
    cm = np.rint(np.minimum(d, DEPTH_MAX_M) / DEPTH_SCALE_M)
    cm = np.where(d > 0, np.maximum(cm, 1), DEPTH_OUTSIDE)  # (0, 5 mm) must not read as "outside"
    cm = np.where(d > DEPTH_MAX_M + 0.5 * DEPTH_SCALE_M, DEPTH_SKY, cm)
    return cm.astype("<u2")


def decode_depth_m(cm: np.ndarray) -> np.ndarray:
    """uint16 cm -> float32 metres (0 outside the lens, inf sky)."""
    d = cm.astype(np.float32) * np.float32(DEPTH_SCALE_M)
    d[cm == DEPTH_SKY] = np.inf
    return d


def encode_jpeg(rgb: np.ndarray, quality: int = JPEG_QUALITY) -> np.ndarray:
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR),
                           [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise RuntimeError("cv2.imencode failed")
    return buf.reshape(-1).astype(np.uint8)


def decode_jpeg(buf: np.ndarray) -> np.ndarray | None:
    """JPEG bytes -> (H, W, 3) uint8 RGB, or None if they do not decode."""
    bgr = cv2.imdecode(np.asarray(buf, np.uint8), cv2.IMREAD_COLOR)
    return None if bgr is None else cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def frame_crc32(jpeg: np.ndarray, depth_cm: np.ndarray, instance: np.ndarray, cls: np.ndarray) -> int:
    """CRC32 of one frame's stored bytes, in this order: JPEG, depth (<u2), instance (<u2), cls (u1)."""
    crc = zlib.crc32(np.ascontiguousarray(jpeg, np.uint8).tobytes())
    crc = zlib.crc32(np.ascontiguousarray(depth_cm, "<u2").tobytes(), crc)
    crc = zlib.crc32(np.ascontiguousarray(instance, "<u2").tobytes(), crc)
    return zlib.crc32(np.ascontiguousarray(cls, np.uint8).tobytes(), crc)


# ---------------------------------------------------------------------------------------------- write
def _fsync_path(path: Path, directory: bool = False) -> None:
    try:
        fd = os.open(path, os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_episode(root, record: EpisodeRecord, *, validate: bool = True, jpeg_quality: int = JPEG_QUALITY,
                  durable: bool = True) -> Path:
    """Write one episode atomically to ``root/episodes/episode_{id:06d}.h5``; returns its path.

    The record is validated first (:meth:`EpisodeRecord.problems`): a ``ValueError`` lists what is
    wrong and nothing is written. An existing file of the same id is replaced (atomically).
    ``durable`` fsyncs the file and the folder so that a power cut cannot leave a renamed but
    empty file. ``validate=False`` exists for tests that need to write broken episodes.
    """
    if validate:
        problems = record.problems()
        if problems:
            raise ValueError(f"episode {record.episode_id}: refusing to write an invalid record: " + "; ".join(problems))
    final = episode_path(root, record.episode_id)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.with_name(final.name + TMP_SUFFIX)
    n, h, w = np.shape(record.rgb)[:3]
    try:
        with h5py.File(tmp, "w") as f:
            a = f.attrs
            a["format"] = FORMAT_NAME
            a["schema_version"] = SCHEMA_VERSION
            a["episode_id"] = int(record.episode_id)
            a["scenario"] = str(record.scenario)
            a["seed"] = int(record.seed)
            a["split"] = str(record.split)
            a["dt_s"] = float(record.dt_s)
            a["generator_version"] = str(record.generator_version)
            a["n_frames"], a["height"], a["width"] = int(n), int(h), int(w)
            a["created_unix"] = time.time()
            a["complete"] = False
            meta = f.create_group("meta")
            for name in META_JSON:
                text = np.frombuffer(to_json(list(record.tags) if name == "tags" else getattr(record, name))
                                     .encode("utf-8"), np.uint8)
                meta.create_dataset(name, data=text, chunks=(len(text),), fletcher32=True)
            img = f.create_group("images")
            jpeg_ds = img.create_dataset("rgb_jpeg", (n,), dtype=h5py.vlen_dtype(np.uint8))
            stored = {}
            for ds_name, (dtype, field) in STORED_IMAGES.items():
                src = np.asarray(getattr(record, field))
                data = encode_depth_cm(src) if field == "depth_m" else src.astype(dtype)
                stored[ds_name] = data
                img.create_dataset(ds_name, data=data, chunks=(1, h, w), **_IMAGE_FILTERS)
            crcs = np.zeros(n, np.uint32)
            rgb = np.asarray(record.rgb)
            for i in range(n):
                buf = encode_jpeg(rgb[i], jpeg_quality)
                jpeg_ds[i] = buf
                crcs[i] = frame_crc32(buf, stored["depth_cm"][i], stored["instance_id"][i], stored["cls"][i])
            img.create_dataset("frame_crc32", data=crcs, chunks=(n,), fletcher32=True)
            vec = f.create_group("vectors")
            for spec in VECTOR_FIELDS:
                data = np.asarray(getattr(record, spec.name)).astype(spec.stored)
                vec.create_dataset(spec.name, data=data, chunks=data.shape, fletcher32=True)
            f.flush()
            a["complete"] = True  # last: a reader that sees it knows every write before it happened
            f.flush()
        if durable:
            _fsync_path(tmp)
        os.replace(tmp, final)
        if durable:
            _fsync_path(final.parent, directory=True)
    except BaseException:
        try:
            tmp.unlink()
        except FileNotFoundError:
            pass
        raise
    return final


# ---------------------------------------------------------------------------------------------- read
def _attr(f, name, default=None):
    v = f.attrs.get(name, default)
    if isinstance(v, bytes):
        v = v.decode()
    if isinstance(v, np.generic):
        v = v.item()
    return v


def _open_h5(path):
    """Open for reading. Files under their final names never change, so no HDF5 file lock is needed."""
    return h5py.File(path, "r", locking=False, rdcc_nbytes=4 << 20)


def _meta_from_file(f, path) -> dict:
    version = _attr(f, "schema_version")
    if version != SCHEMA_VERSION:
        raise BrokenEpisodeError(path, [f"schema_version: file has schema version {version!r}, this reader "
                                        f"reads version {SCHEMA_VERSION} only (regenerate the episode or use a "
                                        f"matching fisheye-follow version)"])
    meta = {k: _attr(f, k) for k in ("format", "schema_version", "episode_id", "scenario", "seed", "split", "dt_s",
                                     "generator_version", "n_frames", "height", "width", "created_unix", "complete")}
    for name in META_JSON:
        try:
            meta[name] = json.loads(bytes(f["meta"][name][()]).decode("utf-8"))
        except KeyError:
            raise BrokenEpisodeError(path, [f"missing: dataset meta/{name}"]) from None
        except OSError as exc:
            raise BrokenEpisodeError(path, [f"checksum: meta/{name}: {exc}"]) from None
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise BrokenEpisodeError(path, [f"metadata: meta/{name} is not JSON ({exc})"]) from None
    meta["complete"] = bool(meta["complete"])
    meta["path"] = str(path)
    return meta


def read_episode_meta(path) -> dict:
    """The metadata of an episode file (attributes and JSON blobs) without reading any frame.

    Raises :class:`BrokenEpisodeError` for files that do not open or have another schema version.
    """
    try:
        with _open_h5(path) as f:
            return _meta_from_file(f, path)
    except OSError as exc:
        raise BrokenEpisodeError(path, [f"unreadable: {exc} (truncated, not HDF5 or missing)"]) from None


def structure_problems(f, path) -> list[str]:
    """Cheap checks of an open episode file (no image data read): version, completeness, every
    dataset present with its dtype and shape, metadata, vectors finite, timestamps uniform."""
    out = []
    if _attr(f, "format") != FORMAT_NAME:
        out.append(f"format: attribute format is {_attr(f, 'format')!r}, expected {FORMAT_NAME!r}")
    version = _attr(f, "schema_version")
    if version != SCHEMA_VERSION:
        return out + [f"schema_version: file has schema version {version!r}, this reader reads version "
                      f"{SCHEMA_VERSION} only (regenerate the episode or use a matching fisheye-follow version)"]
    if _attr(f, "complete", False) is not True:
        out.append("incomplete: attribute complete is not True (the write did not finish)")
    try:
        n, h, w = (int(_attr(f, k)) for k in ("n_frames", "height", "width"))
        dt_s = float(_attr(f, "dt_s"))
    except (TypeError, ValueError):
        return out + ["metadata: attributes n_frames, height, width and dt_s must be numbers"]
    eid = _attr(f, "episode_id")
    if episode_id_of(path) is not None and eid != episode_id_of(path):
        out.append(f"episode_id: attribute episode_id = {eid!r} but the file name says {episode_id_of(path)}")
    if _attr(f, "split") not in ("train", "test"):
        out.append(f"metadata: split is {_attr(f, 'split')!r}")
    for name in META_JSON:
        try:
            json.loads(bytes(f["meta"][name][()]).decode("utf-8"))
        except KeyError:
            out.append(f"missing: dataset meta/{name}")
        except OSError as exc:
            out.append(f"checksum: meta/{name}: {exc}")
        except (UnicodeDecodeError, json.JSONDecodeError):
            out.append(f"metadata: meta/{name} is not valid JSON")
    expect = {"images/rgb_jpeg": ((n,), None), "images/frame_crc32": ((n,), np.dtype(np.uint32))}
    for ds_name, (dtype, _) in STORED_IMAGES.items():
        expect[f"images/{ds_name}"] = ((n, h, w), np.dtype(dtype))
    for spec in VECTOR_FIELDS:
        expect[f"vectors/{spec.name}"] = (spec.concrete_shape(n, h, w), np.dtype(spec.stored))
    for key, (shape, dtype) in expect.items():
        if key not in f:
            out.append(f"missing: dataset {key}")
            continue
        ds = f[key]
        if ds.shape != shape:
            out.append(f"shape: {key} is {ds.shape}, expected {shape} (n_frames={n}, height={h}, width={w})")
        if dtype is not None and ds.dtype != dtype:
            out.append(f"dtype: {key} is {ds.dtype}, expected {dtype}")
        elif dtype is None and h5py.check_vlen_dtype(ds.dtype) != np.dtype(np.uint8):
            out.append(f"dtype: {key} is {ds.dtype}, expected vlen uint8")
    for spec in VECTOR_FIELDS:
        key = f"vectors/{spec.name}"
        if key not in f or f[key].shape != spec.concrete_shape(n, h, w):
            continue
        try:
            arr = f[key][()]
        except OSError as exc:
            out.append(f"checksum: {key}: {exc}")
            continue
        if arr.dtype.kind == "f" and not np.isfinite(arr).all():
            bad = np.nonzero(~np.isfinite(arr.reshape(n, -1)).all(1))[0]
            out.append(f"non_finite: {key} has NaN/inf at frame(s) {bad[:5].tolist()}"
                       + (f" ({len(bad)} frames)" if len(bad) > 5 else ""))
        if spec.name == "t_s" and np.isfinite(arr).all():
            out += timestamp_problems(arr.astype(np.float64), dt_s)
    return out


_VALIDATED: dict[str, tuple] = {}  # path -> (mtime_ns, size) validated in this process


class EpisodeReader:
    """Lazy, validated reader of one episode file.

    Nothing is opened in ``__init__``: the HDF5 file is opened on first use in the process that
    uses it (a DataLoader worker), and reopened after a fork. Pickling drops the open handle.
    The first open in a process runs :func:`structure_problems`; any problem raises
    :class:`BrokenEpisodeError`. Every frame read verifies the frame's CRC32 (``verify_crc``) and
    HDF5's Fletcher-32 checksums, so corrupt data raises instead of being returned.
    """

    def __init__(self, path, *, validate: bool = True, verify_crc: bool = True):
        self.path = Path(path)
        self.validate = validate
        self.verify_crc = verify_crc
        self._h5 = None
        self._pid = None
        self._meta = None
        self._vectors = None

    # ------------------------------------------------------------------ handle
    def __getstate__(self):
        state = self.__dict__.copy()
        state["_h5"], state["_pid"] = None, None
        return state

    def _file(self):
        if self._h5 is not None and self._pid == os.getpid():
            return self._h5
        self._h5 = None  # a handle inherited through fork is not used (nor closed) here
        try:
            f = _open_h5(self.path)
        except OSError as exc:
            raise BrokenEpisodeError(self.path, [f"unreadable: {exc} (truncated, not HDF5 or missing)"]) from None
        try:
            key = str(self.path.resolve())
            st = self.path.stat()
            sig = (st.st_mtime_ns, st.st_size)
            if self.validate and _VALIDATED.get(key) != sig:
                problems = structure_problems(f, self.path)
                if problems:
                    raise BrokenEpisodeError(self.path, problems)
                _VALIDATED[key] = sig
            if self._meta is None:
                self._meta = _meta_from_file(f, self.path)
        except BaseException:
            f.close()
            raise
        self._h5, self._pid = f, os.getpid()
        return f

    def open(self) -> "EpisodeReader":
        self._file()
        return self

    def close(self) -> None:
        if self._h5 is not None and self._pid == os.getpid():
            try:
                self._h5.close()
            except Exception:  # noqa: BLE001 - closing during interpreter shutdown
                pass
        self._h5 = None

    def __enter__(self):
        return self.open()

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        self.close()

    # ------------------------------------------------------------------ metadata
    @property
    def meta(self) -> dict:
        if self._meta is None:
            self._file()
        return self._meta

    def __len__(self) -> int:
        return int(self.meta["n_frames"])

    @property
    def image_hw(self) -> tuple[int, int]:
        return int(self.meta["height"]), int(self.meta["width"])

    def vectors(self) -> dict[str, np.ndarray]:
        """Every per-frame vector, ``(N, ...)`` in its stored dtype (cached)."""
        if self._vectors is None:
            f = self._file()
            out = {}
            for name in VECTOR_NAMES:
                try:
                    out[name] = f["vectors"][name][()]
                except OSError as exc:
                    raise BrokenEpisodeError(self.path, [f"checksum: vectors/{name}: {exc}"]) from None
            self._vectors = out
        return self._vectors

    # ------------------------------------------------------------------ frames
    def _read_raw(self, sel):
        f = self._file()
        img = f["images"]
        raw = {}
        for name in ("rgb_jpeg", "depth_cm", "instance_id", "cls", "frame_crc32"):
            try:
                raw[name] = img[name][sel]
            except OSError as exc:
                raise BrokenEpisodeError(self.path, [f"checksum: images/{name} frames {_sel_text(sel)}: {exc}"]) from None
        return raw

    def frames(self, indices, images=("rgb", "depth_m", "instance_id", "cls")) -> dict[str, np.ndarray]:
        """Frames ``indices`` stacked: ``rgb (T, H, W, 3) uint8``, ``depth_m (T, H, W) float32``,
        ``instance_id (T, H, W) int32``, ``cls (T, H, W) uint8`` (those named in ``images``) and every
        per-frame vector ``(T, ...)``."""
        idx = np.asarray(list(indices) if not isinstance(indices, (np.ndarray, range)) else indices, np.int64)
        n = len(self)
        if idx.ndim != 1 or len(idx) == 0:
            raise ValueError("indices must be a non-empty 1-D sequence")
        if idx.min() < -n or idx.max() >= n:
            raise IndexError(f"{self.path.name}: frame index out of range [0, {n})")
        idx = np.where(idx < 0, idx + n, idx)
        if len(idx) == 1 or (np.diff(idx) == 1).all():
            raw = self._read_raw(slice(int(idx[0]), int(idx[-1]) + 1))
        else:
            parts = [self._read_raw(slice(int(i), int(i) + 1)) for i in idx]
            raw = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
        if self.verify_crc:
            for j, i in enumerate(idx):
                got = frame_crc32(raw["rgb_jpeg"][j], raw["depth_cm"][j], raw["instance_id"][j], raw["cls"][j])
                if got != int(raw["frame_crc32"][j]):
                    raise BrokenEpisodeError(self.path, [f"crc32: frame {int(i)}: stored {int(raw['frame_crc32'][j]):#010x}, "
                                                         f"computed {got:#010x} (the stored bytes changed)"])
        out: dict[str, np.ndarray] = {}
        h, w = self.image_hw
        if "rgb" in images:
            rgb = np.empty((len(idx), h, w, 3), np.uint8)
            for j, buf in enumerate(raw["rgb_jpeg"]):
                im = decode_jpeg(buf)
                if im is None or im.shape != (h, w, 3):
                    raise BrokenEpisodeError(self.path, [f"jpeg: frame {int(idx[j])} does not decode to {h}x{w}x3"])
                rgb[j] = im
            out["rgb"] = rgb
        if "depth_m" in images:
            out["depth_m"] = decode_depth_m(raw["depth_cm"])
        if "instance_id" in images:
            out["instance_id"] = raw["instance_id"].astype(np.int32)
        if "cls" in images:
            out["cls"] = raw["cls"]
        vec = self.vectors()
        for name in VECTOR_NAMES:
            out[name] = vec[name][idx]
        return out

    def frame(self, i: int, images=("rgb", "depth_m", "instance_id", "cls")) -> dict[str, np.ndarray]:
        """One frame: the arrays of :meth:`frames` without the leading axis."""
        return {k: v[0] for k, v in self.frames([int(i)], images).items()}


def _sel_text(sel) -> str:
    if isinstance(sel, slice):
        return f"{sel.start}..{sel.stop - 1}"
    return str(sel)


# ---------------------------------------------------------------------------------------------- manifest
def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + TMP_SUFFIX)
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def scan_episodes(root) -> tuple[list[dict], list[dict]]:
    """Metadata of every episode (no image read) and the files whose metadata does not read."""
    good, bad = [], []
    for p in list_episodes(root):
        try:
            good.append(read_episode_meta(p))
        except BrokenEpisodeError as exc:
            bad.append({"file": p.name, "reasons": exc.reasons})
    return good, bad


def write_manifest(root, config: dict) -> Path:
    """Write ``root/dataset.json`` atomically from a scan of the episodes; returns its path.

    It holds the schema version, the generator ``config`` (JSON-able), the counts of episodes and
    frames per split and per scenario, one line per episode and the files that did not read.
    """
    metas, unreadable = scan_episodes(root)
    counts = {"episodes": {s: 0 for s in ("train", "test")}, "frames": {s: 0 for s in ("train", "test")}}
    scenarios: dict[str, dict] = {}
    for m in metas:
        s = m["split"]
        counts["episodes"][s] = counts["episodes"].get(s, 0) + 1
        counts["frames"][s] = counts["frames"].get(s, 0) + int(m["n_frames"])
        sc = scenarios.setdefault(m["scenario"], {"episodes": {}, "frames": {}})
        sc["episodes"][s] = sc["episodes"].get(s, 0) + 1
        sc["frames"][s] = sc["frames"].get(s, 0) + int(m["n_frames"])
    manifest = {
        "format": "fisheye-follow-dataset",
        "schema_version": SCHEMA_VERSION,
        "created_unix": time.time(),
        "generator_config": config,
        "generator_versions": sorted({str(m["generator_version"]) for m in metas}),
        "counts": counts,
        "scenarios": scenarios,
        "episodes": [{"episode_id": m["episode_id"], "file": Path(m["path"]).name, "split": m["split"],
                      "scenario": m["scenario"], "seed": m["seed"], "n_frames": m["n_frames"],
                      "tags": m["tags"]} for m in metas],
        "unreadable": unreadable,
    }
    path = Path(root) / MANIFEST_NAME
    Path(root).mkdir(parents=True, exist_ok=True)
    _atomic_write_text(path, json.dumps(json.loads(to_json(manifest)), indent=1, sort_keys=True) + "\n")
    return path


def read_manifest(root) -> dict:
    """The manifest ``root/dataset.json`` (FileNotFoundError when there is none)."""
    return json.loads((Path(root) / MANIFEST_NAME).read_text(encoding="utf-8"))
