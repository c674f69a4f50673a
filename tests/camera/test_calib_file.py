"""calib_results.txt: reading, writing, and one clear error for every kind of malformed file."""

import math
import subprocess
import sys

import numpy as np
import pytest

from fisheye_follow.camera import DEFAULT_CALIB_PATH, format_calib_results, read_calib_results, write_calib_results
from fisheye_follow.errors import CalibrationFormatError

GOOD = """#polynomial coefficients for the DIRECT mapping function (ocam_model.ss in MATLAB). These are used by cam2world

5 -3.468e+02 0.000000e+00 1.2806e-03 -1.0375e-06 1.8633e-09

#polynomial coefficients for the inverse mapping function (ocam_model.invpol in MATLAB). These are used by world2cam

4 500.0 300.0 20.0 1.0

#center: "row" and "column", starting from 0 (C convention)

478.6 651.9

#affine parameters "c", "d", "e"

0.9998 -0.0015 0.0021

#image size: "height" and "width"

960 1280
"""


def write(tmp_path, text, name="calib_results.txt"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_reads_ocamcalib_file(tmp_path):
    cam = read_calib_results(write(tmp_path, GOOD))
    assert cam.pol == (-346.8, 0.0, 1.2806e-03, -1.0375e-06, 1.8633e-09)
    assert cam.invpol == (500.0, 300.0, 20.0, 1.0)
    assert (cam.xc, cam.yc, cam.c, cam.d, cam.e) == (478.6, 651.9, 0.9998, -0.0015, 0.0021)
    assert (cam.height, cam.width) == (960, 1280)


def test_write_read_round_trip_is_lossless(tmp_path):
    cam = read_calib_results(DEFAULT_CALIB_PATH, math.radians(109))
    out = write_calib_results(cam, tmp_path / "copy.txt")
    again = read_calib_results(out, math.radians(109))
    assert again.pol == cam.pol and again.invpol == cam.invpol
    assert (again.xc, again.yc, again.c, again.d, again.e, again.width, again.height) == (
        cam.xc, cam.yc, cam.c, cam.d, cam.e, cam.width, cam.height)
    assert format_calib_results(again) == format_calib_results(cam)
    assert not list(tmp_path.glob("*.tmp"))


CASES = {
    # name: (transform of GOOD, line expected in the message, words expected in the message)
    "empty file": (lambda s: "", None, "empty file"),
    "only blank lines": (lambda s: "\n\n  \n", None, "empty file"),
    "missing section": (lambda s: s.split("#affine")[0], 12, "affine parameters"),
    "missing image size": (lambda s: s.split("#image size")[0], 16, "image size"),
    "wrong pol count": (lambda s: s.replace("5 -3.468e+02", "6 -3.468e+02"), 3, "6 coefficients"),
    "wrong invpol count": (lambda s: s.replace("4 500.0", "3 500.0"), 7, "3 coefficients"),
    "non-numeric value": (lambda s: s.replace("1.2806e-03", "1.28O6e-03"), 3, "'1.28O6e-03'"),
    "non-numeric count": (lambda s: s.replace("4 500.0", "four 500.0"), 7, "coefficient count"),
    "fractional count": (lambda s: s.replace("4 500.0", "4.5 500.0"), 7, "positive integer count"),
    "centre with one value": (lambda s: s.replace("478.6 651.9", "478.6"), 11, "2 numbers for the centre"),
    "affine with four values": (lambda s: s.replace("0.9998 -0.0015 0.0021", "0.9998 -0.0015 0.0021 1"), 15,
                                "3 numbers for the affine"),
    "fractional size": (lambda s: s.replace("960 1280", "960.5 1280"), 19, "positive integers"),
    "nan value": (lambda s: s.replace("478.6 651.9", "nan 651.9"), 11, "finite numbers"),
    "data before any header": (lambda s: "1 2 3\n" + s, 1, "section header"),
    "section given twice": (lambda s: s + "#center: again\n1 2\n", 20, "only once"),
    "zero a0": (lambda s: s.replace("5 -3.468e+02", "5 0.0"), 3, "non-zero a0"),
    "singular affine": (lambda s: s.replace("0.9998 -0.0015 0.0021", "1 1 1"), 15, "non-singular"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_malformed_file_names_file_line_and_expectation(tmp_path, case):
    transform, line, words = CASES[case]
    path = write(tmp_path, transform(GOOD))
    with pytest.raises(CalibrationFormatError) as info:
        read_calib_results(path)
    msg = str(info.value)
    assert str(path) in msg and "expected" in msg and words in msg, msg
    if line is not None:
        assert f"{path}:{line}:" in msg, msg
        assert info.value.line == line


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(CalibrationFormatError, match="no such file"):
        read_calib_results(tmp_path / "absent.txt")
    p = tmp_path / "binary.txt"
    p.write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(CalibrationFormatError, match="text file"):
        read_calib_results(p)


def test_cli_reports_malformed_file_without_traceback(tmp_path):
    bad = write(tmp_path, GOOD.replace("478.6 651.9", "478.6"))
    proc = subprocess.run([sys.executable, "-m", "fisheye_follow.cli", "camera", str(bad), "--out",
                           str(tmp_path / "g.png")], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert f"{bad}:11: expected 2 numbers for the centre" in proc.stderr


def test_cli_camera_prints_fov_and_writes_grid_picture(tmp_path):
    out = tmp_path / "grid.png"
    proc = subprocess.run([sys.executable, "-m", "fisheye_follow.cli", "camera", "--out", str(out)],
                          capture_output=True, text=True, check=True)
    assert "horizontal 216.00 deg" in proc.stdout and "1920 x 1080" in proc.stdout
    import cv2
    img = cv2.imread(str(out))
    assert img.shape == (1080, 1920, 3)
    assert (img[0, 0] == 0).all()  # corner outside the lens circle is black
    bright = (img.max(axis=2) > 120).mean()
    assert 0.005 < bright < 0.3  # grid lines are drawn, but do not fill the picture
