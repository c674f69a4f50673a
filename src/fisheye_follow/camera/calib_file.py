"""Read and write OCamCalib's ``calib_results.txt``.

The file has five sections, each a ``#`` comment line followed by one data line::

    #polynomial coefficients for the DIRECT mapping function (ocam_model.ss in MATLAB). ...
    5 -5.8e+02 0.0e+00 6.1e-04 -1.9e-07 2.3e-10        <- count, then a0 a1 a2 ...
    #polynomial coefficients for the inverse mapping function (ocam_model.invpol in MATLAB). ...
    14 1013.2 658.9 ...                                  <- count, then the coefficients
    #center: "row" and "column", starting from 0 (C convention)
    541.3 957.4                                          <- xc (row), yc (column)
    #affine parameters "c", "d", "e"
    1.0003 0.0002 -0.0001
    #image size: "height" and "width"
    1080 1920

Any error raises :class:`~fisheye_follow.errors.CalibrationFormatError` naming the file, the line and
what was expected there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import CalibrationFormatError
from .ocam import OcamCamera


@dataclass(frozen=True)
class _Section:
    key: str
    title: str  # how errors name it
    header: str  # the comment line the writer emits
    keywords: tuple[str, ...]  # words that identify its header when reading


SECTIONS = (
    _Section("pol", "the DIRECT polynomial (pol)",
             "#polynomial coefficients for the DIRECT mapping function (ocam_model.ss in MATLAB). "
             "These are used by cam2world", ("direct", "ocam_model.ss")),
    _Section("invpol", "the inverse polynomial (invpol)",
             "#polynomial coefficients for the inverse mapping function (ocam_model.invpol in MATLAB). "
             "These are used by world2cam", ("inverse", "invpol")),
    _Section("center", "the centre (row, column)",
             '#center: "row" and "column", starting from 0 (C convention)', ("center", "centre")),
    _Section("affine", "the affine parameters (c, d, e)", '#affine parameters "c", "d", "e"', ("affine",)),
    _Section("size", "the image size (height, width)", '#image size: "height" and "width"',
             ("image size", "height")),
)


def _identify(header: str) -> _Section | None:
    text = header.lower()
    # test the specific sections first: "inverse" headers also mention "mapping function"
    for key in ("invpol", "pol", "center", "affine", "size"):
        sec = next(s for s in SECTIONS if s.key == key)
        if any(k in text for k in sec.keywords):
            return sec
    return None


def _numbers(path, lineno, tokens, what) -> list[float]:
    out = []
    for tok in tokens:
        try:
            value = float(tok)
        except ValueError:
            raise CalibrationFormatError(path, lineno, f"numbers for {what}", f"{tok!r}") from None
        if not math.isfinite(value):
            raise CalibrationFormatError(path, lineno, f"finite numbers for {what}", f"{tok!r}")
        out.append(value)
    return out


def _parse_polynomial(path, lineno, tokens, title) -> tuple[float, ...]:
    if not tokens:
        raise CalibrationFormatError(path, lineno, f"a count followed by the coefficients of {title}",
                                     "an empty line")
    count_f = _numbers(path, lineno, tokens[:1], f"the coefficient count of {title}")[0]
    if count_f != int(count_f) or count_f < 1:
        raise CalibrationFormatError(path, lineno, f"a positive integer count for {title}", tokens[0])
    count = int(count_f)
    values = _numbers(path, lineno, tokens[1:], title)
    if len(values) != count:
        raise CalibrationFormatError(path, lineno, f"{count} coefficients of {title} (as its count says)",
                                     f"{len(values)}")
    return tuple(values)


def _parse_fixed(path, lineno, tokens, title, n) -> list[float]:
    values = _numbers(path, lineno, tokens, title)
    if len(values) != n:
        raise CalibrationFormatError(path, lineno, f"{n} numbers for {title}", f"{len(values)}")
    return values


def read_calib_results(path: str | Path, max_incidence_rad: float | None = None) -> OcamCamera:
    """Read an OCamCalib ``calib_results.txt`` into an :class:`OcamCamera`."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except FileNotFoundError:
        raise CalibrationFormatError(path, 0, "an existing calib_results.txt file", "no such file") from None
    except UnicodeDecodeError:
        raise CalibrationFormatError(path, 0, "a text file", "binary data") from None
    lines = text.splitlines()
    if not any(line.strip() for line in lines):
        raise CalibrationFormatError(
            path, 0, "the five OCamCalib sections (pol, invpol, centre, affine, image size)", "an empty file")

    data: dict[str, tuple[int, list[str]]] = {}
    current: _Section | None = None
    order = iter(SECTIONS)
    for lineno, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            current = _identify(line)
            if current is None:  # an unknown header: take the next section in OCamCalib's order
                current = next((s for s in order if s.key not in data), None)
            if current is not None and current.key in data:
                raise CalibrationFormatError(path, lineno, f"{current.title} only once", "a second header")
            continue
        if current is None:
            raise CalibrationFormatError(path, lineno, "a '#' section header before the data", repr(line[:40]))
        if current.key in data:
            raise CalibrationFormatError(path, lineno, f"one data line for {current.title}", "a second line")
        data[current.key] = (lineno, line.split())

    last_line = len(lines)
    for sec in SECTIONS:
        if sec.key not in data:
            raise CalibrationFormatError(path, last_line, f"a section with {sec.title}", "none in the file")

    pol = _parse_polynomial(path, *data["pol"], "the DIRECT polynomial (pol)")
    invpol = _parse_polynomial(path, *data["invpol"], "the inverse polynomial (invpol)")
    xc, yc = _parse_fixed(path, *data["center"], "the centre (row, column)", 2)
    c, d, e = _parse_fixed(path, *data["affine"], "the affine parameters (c, d, e)", 3)
    size_line, size_tokens = data["size"]
    height, width = _parse_fixed(path, size_line, size_tokens, "the image size (height, width)", 2)
    if height != int(height) or width != int(width) or height < 1 or width < 1:
        raise CalibrationFormatError(path, size_line, "two positive integers for the image size", " ".join(size_tokens))
    if pol[0] == 0.0:
        raise CalibrationFormatError(path, data["pol"][0], "a non-zero a0 (the first coefficient of pol)", "0")
    if abs(c - d * e) < 1e-12:
        raise CalibrationFormatError(path, data["affine"][0], "a non-singular affine matrix [[c, d], [e, 1]]",
                                     f"c - d*e = {c - d * e}")
    return OcamCamera(pol=pol, invpol=invpol, xc=xc, yc=yc, c=c, d=d, e=e,
                      height=int(height), width=int(width), max_incidence_rad=max_incidence_rad)


def format_calib_results(cam: OcamCamera) -> str:
    """The text of ``calib_results.txt`` for ``cam`` (OCamCalib's layout, full float precision)."""
    def poly(values):
        return f"{len(values)} " + " ".join(f"{v:.17g}" for v in values)

    body = {
        "pol": poly(cam.pol),
        "invpol": poly(cam.invpol),
        "center": f"{cam.xc:.17g} {cam.yc:.17g}",
        "affine": f"{cam.c:.17g} {cam.d:.17g} {cam.e:.17g}",
        "size": f"{cam.height} {cam.width}",
    }
    parts = []
    for sec in SECTIONS:
        parts += [sec.header, "", body[sec.key], "", ""]
    return "\n".join(parts).rstrip("\n") + "\n"


def write_calib_results(cam: OcamCamera, path: str | Path) -> Path:
    """Write ``cam`` as ``calib_results.txt`` (atomically: temporary file, then rename)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(format_calib_results(cam), encoding="utf-8")
    tmp.replace(path)
    return path
