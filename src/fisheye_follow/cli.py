"""The ``fisheye-follow`` command: one CLI, one subcommand per job.

User errors (a malformed file, a missing scenario) are printed as one line without a traceback and
exit with status 2.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from .errors import FisheyeFollowError


def _cmd_camera(args) -> int:
    from .camera import CameraMount, FisheyeRig, default_rig, read_calib_results
    from .camera.ground_grid import write_ground_grid

    rig = default_rig()
    if args.calib_file is not None:
        max_inc = None if args.max_incidence_deg is None else math.radians(args.max_incidence_deg)
        cam = read_calib_results(args.calib_file, max_inc)
        m = args.mount
        mount = rig.mount if m is None else CameraMount(m[0], m[1], m[2], *map(math.radians, m[3:]))
        rig = FisheyeRig(cam, mount)
    cam = rig.camera
    fov = cam.fov_deg()
    cu, cv = cam.centre_uv
    mt = rig.mount
    lines = [
        f"image size        : {cam.width} x {cam.height} px",
        f"distortion centre : u={cu:.2f} v={cv:.2f} px (OCam row xc={cam.xc:.2f}, column yc={cam.yc:.2f})",
        f"field of view     : horizontal {fov['horizontal']:.2f} deg, vertical {fov['vertical']:.2f} deg, "
        f"lens circle {fov['lens_circle']:.2f} deg",
        f"polynomials       : pol degree {len(cam.pol) - 1}, invpol degree {len(cam.invpol) - 1}",
        f"mount             : x={mt.x_m:.2f} y={mt.y_m:.2f} z={mt.z_m:.2f} m, roll={math.degrees(mt.roll_rad):.1f} "
        f"pitch={math.degrees(mt.pitch_rad):.1f} yaw={math.degrees(mt.yaw_rad):.1f} deg",
    ]
    print("\n".join(lines))
    out = write_ground_grid(rig, args.out, [f"HFOV {fov['horizontal']:.1f} deg, 1 m ground grid",
                                            "red: rear axle x=0, green: centre line y=0"])
    print(f"ground grid picture: {out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fisheye-follow", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("camera", help="describe a calibration and draw the projected 1 m ground grid")
    p.add_argument("calib_file", nargs="?", type=Path, help="OCamCalib calib_results.txt (default: the shipped sensor)")
    p.add_argument("--max-incidence-deg", type=float, default=None,
                   help="edge of the lens circle (default: where the polynomial stops being monotonic)")
    p.add_argument("--mount", type=float, nargs=6, metavar=("X", "Y", "Z", "ROLL", "PITCH", "YAW"),
                   help="mount in metres and degrees (default: the shipped mount)")
    p.add_argument("--out", type=Path, default=Path("out/camera_ground_grid.png"), help="picture to write")
    p.set_defaults(func=_cmd_camera)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except FisheyeFollowError as exc:
        print(f"fisheye-follow {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
