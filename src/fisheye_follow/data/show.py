"""Look at a dataset: statistics (:func:`dataset_summary`) and a sheet of labelled sample frames.

Command line: ``python -m fisheye_follow.data.show DIR [--out sheet.png] [--n 8] [--seed 0]`` prints
the summary as JSON and writes the sheet.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

import numpy as np

from ..camera.calib_file import read_calib_results
from ..camera.mount import CameraMount, FisheyeRig
from .episode_store import EpisodeReader, list_episodes, read_episode_meta
from .schema import CLASS_NAMES, LEAD_INSTANCE_ID, BrokenEpisodeError

#: Colours (RGB 0..1) of the classes in the sheet's class panel.
CLASS_COLOURS = np.array([
    (0.00, 0.00, 0.00),  # invalid
    (0.55, 0.75, 0.95),  # sky
    (0.45, 0.45, 0.45),  # ground
    (0.55, 0.40, 0.25),  # static
    (1.00, 0.15, 0.15),  # lead
    (0.20, 0.45, 1.00),  # vehicle
    (1.00, 0.75, 0.10),  # cyclist
    (0.80, 0.20, 0.90),  # pedestrian
])
_LEAD_TINT = (1.0, 0.0, 0.85)  # magenta: rarely a car colour
_DISTRIBUTIONS = ("ego_speed_mps", "lead_speed_mps", "gap_m", "e_long_m", "e_lat_m")


# ---------------------------------------------------------------------------------------------- camera
def rig_from_camera_dict(d: dict, image_size: tuple[int, int] | None = None) -> FisheyeRig:
    """The rig of an episode's ``camera`` dict, resized to ``image_size`` (W, H), by default the
    dict's ``image_size``.

    ``d = {"calib_results_txt": str, "max_incidence_deg": float, "mount": {x_m, y_m, z_m, roll_deg,
    pitch_deg, yaw_deg}, "image_size": [W, H]}``.
    """
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "calib_results.txt"
        path.write_text(d["calib_results_txt"], encoding="utf-8")
        max_inc = d.get("max_incidence_deg")
        cam = read_calib_results(path, None if max_inc is None else math.radians(float(max_inc)))
    m = d["mount"]
    mount = CameraMount(float(m["x_m"]), float(m["y_m"]), float(m["z_m"]), math.radians(float(m.get("roll_deg", 0.0))),
                        math.radians(float(m.get("pitch_deg", 0.0))), math.radians(float(m.get("yaw_deg", 0.0))))
    size = image_size if image_size is not None else d.get("image_size")
    if size is not None and tuple(int(s) for s in size) != (cam.width, cam.height):
        cam = cam.resized(int(size[0]), int(size[1]))
    return FisheyeRig(cam, mount)


# ---------------------------------------------------------------------------------------------- summary
def _stats(x) -> dict:
    x = np.asarray(x, np.float64).ravel()
    if len(x) == 0:
        return {"n": 0}
    q = np.percentile(x, [5, 50, 95])
    return {"n": int(len(x)), "mean": float(x.mean()), "std": float(x.std()), "min": float(x.min()),
            "p05": float(q[0]), "p50": float(q[1]), "p95": float(q[2]), "max": float(x.max())}


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def dataset_summary(root) -> dict:
    """Counts and distributions of a dataset (reads metadata and vectors, no images).

    Keys: ``episodes``, ``frames``, ``duration_s`` (per split), ``by_scenario``, ``by_tag`` (episodes
    and frames per split), ``by_condition`` (categorical conditions: counts per value; numeric ones:
    statistics over episodes), ``distributions`` (per-frame statistics of speeds, gap, gap error,
    lateral error, per split and overall), ``lead_visibility`` (fraction of frames with the lead in
    view, visible pixels when in view), ``lead_stops`` (frames with the lead at rest; episodes whose
    lead comes to rest within the scenario, and how many of them recorded that stop: a window from
    the start of a long scenario misses it), ``broken`` (files that failed validation, with reasons).
    """
    counts = {k: defaultdict(float) for k in ("episodes", "frames", "duration_s")}
    by_scenario: dict = defaultdict(lambda: defaultdict(lambda: defaultdict(int)))
    by_tag: dict = defaultdict(lambda: defaultdict(lambda: defaultdict(int)))
    cat_cond: dict = defaultdict(lambda: defaultdict(lambda: defaultdict(int)))
    num_cond: dict = defaultdict(list)
    series: dict = defaultdict(lambda: defaultdict(list))
    visible: dict = defaultdict(list)
    stops = {"frames": 0, "frames_lead_stopped": 0, "episodes_lead_stops": 0, "episodes_stop_recorded": 0}
    broken = {}
    for path in list_episodes(root):
        try:
            with EpisodeReader(path) as r:
                m, v = r.meta, r.vectors()
        except BrokenEpisodeError as exc:
            broken[path.name] = exc.reasons
            continue
        s, n = m["split"], int(m["n_frames"])
        counts["episodes"][s] += 1
        counts["frames"][s] += n
        counts["duration_s"][s] += n * float(m["dt_s"])
        by_scenario[m["scenario"]]["episodes"][s] += 1
        by_scenario[m["scenario"]]["frames"][s] += n
        for tag in m["tags"]:
            by_tag[tag]["episodes"][s] += 1
            by_tag[tag]["frames"][s] += n
        for key, val in _flatten(m["conditions"]).items():
            if isinstance(val, (int, float)) and not isinstance(val, bool):
                num_cond[key].append(float(val))
            else:
                cat_cond[key][json.dumps(val) if not isinstance(val, str) else val][s] += 1
        for name in _DISTRIBUTIONS:
            series[name][s].append(v[name])
        visible[s].append(v["lead_visible_px"])
        _count_stops(stops, m["spec"], v)

    def plain(d):
        return {k: plain(x) for k, x in d.items()} if isinstance(d, dict) else d

    def cat(parts):
        return np.concatenate(parts) if parts else np.zeros(0)

    distributions = {}
    for name, per_split in series.items():
        distributions[name] = {s: _stats(cat(p)) for s, p in sorted(per_split.items())}
        distributions[name]["all"] = _stats(cat([x for p in per_split.values() for x in p]))
    vis = {}
    for s, parts in sorted(visible.items()):
        px = cat(parts)
        vis[s] = {"fraction_frames_visible": float((px > 0).mean()) if len(px) else 0.0,
                  "visible_px_when_visible": _stats(px[px > 0])}
    return {
        "episodes": {k: int(x) for k, x in counts["episodes"].items()},
        "frames": {k: int(x) for k, x in counts["frames"].items()},
        "duration_s": dict(counts["duration_s"]),
        "by_scenario": plain(by_scenario),
        "by_tag": plain(by_tag),
        "by_condition": {**plain(cat_cond), **{k: _stats(x) for k, x in num_cond.items()}},
        "distributions": distributions,
        "lead_visibility": vis,
        "lead_stops": {**stops, "fraction_frames_lead_stopped": stops["frames_lead_stopped"] / max(stops["frames"], 1)},
        "broken": broken,
    }


def _count_stops(stops: dict, spec: dict, v: dict, stopped_mps: float = 0.05) -> None:
    """Add one episode to the ``lead_stops`` counts (in place)."""
    stops["frames"] += len(v["lead_speed_mps"])
    stops["frames_lead_stopped"] += int((np.asarray(v["lead_speed_mps"]) < stopped_mps).sum())
    if "lead_phases" not in spec:
        return
    from ..sim.speed_profile import SpeedProfile
    from .generate import first_stop_in_scenario_s

    profile = SpeedProfile.from_dicts(spec["lead_phases"], spec.get("lead_initial_speed_mps", 0.0))
    t_stop = first_stop_in_scenario_s(profile, float(spec.get("duration_s", np.inf)))
    if t_stop is None:
        return
    stops["episodes_lead_stops"] += 1
    stops["episodes_stop_recorded"] += int(len(v["t_s"]) > 0 and t_stop <= float(v["t_s"][-1]))


# ---------------------------------------------------------------------------------------------- sheet
def _depth_picture(depth: np.ndarray) -> np.ndarray:
    """(H, W, 3) float: log depth 1..120 m in turbo, sky light blue, outside the lens black."""
    import matplotlib

    finite = np.isfinite(depth) & (depth > 0)
    t = np.clip(np.log(np.maximum(depth, 1e-3) / 1.0) / np.log(120.0), 0, 1)
    pic = matplotlib.colormaps["turbo"](t)[..., :3]
    pic[~finite] = CLASS_COLOURS[1]
    pic[depth == 0] = 0.0
    return pic


def _pick_samples(paths, n, seed, split):
    """``n`` (path, frame) pairs: episodes drawn uniformly (without replacement when possible), then a frame."""
    rng = np.random.default_rng(seed)
    eps = []
    for p in paths:
        try:
            meta = read_episode_meta(p)
        except BrokenEpisodeError:
            continue
        if split is None or meta["split"] == split:
            eps.append((p, int(meta["n_frames"])))
    if not eps:
        return []
    chosen = rng.choice(len(eps), size=n, replace=len(eps) < n)
    picks = [(eps[e][0], int(rng.integers(eps[e][1]))) for e in chosen]
    return sorted(picks, key=lambda pi: (str(pi[0]), pi[1]))


def write_sample_sheet(root, out_png, n: int = 8, seed: int = 0, split: str | None = None) -> Path:
    """A PNG of ``n`` random frames (reproducible by ``seed``), one row each.

    Columns: the RGB with the lead mask overlaid in red (semi-transparent), the expert waypoints
    projected through the episode's camera (with that frame's vibration) as a line of dots
    (yellow -> red = 0.3 s -> 3.0 s) and the lead's rear-axle pose as a cyan marker and heading
    arrow; the depth (log colour scale 1-120 m, sky light blue, outside the lens black); the classes.
    The row title gives episode, frame, split, scenario, speeds, gap, lateral error, lead pixels.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    paths = list_episodes(root)
    samples = _pick_samples(paths, n, seed, split)
    if not samples:
        raise ValueError(f"{root}: no episodes to draw")
    rigs: dict = {}
    first_h, first_w = None, None
    rows = []
    for path, i in samples:
        with EpisodeReader(path) as r:
            fr = r.frame(i)
            meta = r.meta
        h, w = fr["rgb"].shape[:2]
        first_h, first_w = first_h or h, first_w or w
        key = (str(path), h, w)
        if key not in rigs:
            try:
                rigs[key] = rig_from_camera_dict(meta["camera"], (w, h))
            except (KeyError, TypeError, ValueError) as exc:
                rigs[key] = exc
        rows.append((path, i, fr, meta, rigs[key]))

    # layout in inches: one row per sample (a text line, then three panels), legend and depth scale below
    panel_w, gap, margin = 4.2, 0.08, 0.12
    panel_h = panel_w * first_h / first_w
    text_h, legend_h = 0.42, 0.75
    fig_w = 3 * panel_w + 2 * gap + 2 * margin
    fig_h = len(rows) * (panel_h + text_h) + legend_h + margin
    fig = plt.figure(figsize=(fig_w, fig_h))

    def axes_at(row, col):
        x = margin + col * (panel_w + gap)
        y = fig_h - margin - (row + 1) * (panel_h + text_h) + 0.04
        return fig.add_axes((x / fig_w, y / fig_h, panel_w / fig_w, panel_h / fig_h))

    def corner_label(a, text):
        a.text(0.01, 0.02, text, transform=a.transAxes, fontsize=7, color="white", va="bottom", ha="left",
               bbox=dict(boxstyle="round,pad=0.2", fc="black", ec="none", alpha=0.6))

    for r_i, (path, i, fr, meta, rig) in enumerate(rows):
        ax = [axes_at(r_i, c) for c in range(3)]
        rgb = fr["rgb"].astype(np.float32) / 255.0
        lead = fr["instance_id"] == LEAD_INSTANCE_ID
        overlay = rgb.copy()
        overlay[lead] = 0.5 * rgb[lead] + 0.5 * np.array(_LEAD_TINT)
        h, w = lead.shape
        ax[0].imshow(overlay, interpolation="nearest")
        if lead.any():
            ax[0].contour(lead.astype(np.float32), levels=[0.5], colors=[_LEAD_TINT], linewidths=0.8)
        if isinstance(rig, FisheyeRig):
            jitter = [float(x) for x in fr["camera_jitter_rad"]]
            frig = FisheyeRig(rig.camera, rig.mount.perturbed(*jitter))
            wp = np.asarray(fr["waypoints_ego"], np.float64)
            pts = np.concatenate([wp, np.zeros((len(wp), 1))], axis=1)
            uv, ok = frig.project_vehicle_points(pts)
            uv, ok = np.asarray(uv), np.asarray(ok, bool)
            if ok.any():
                ax[0].plot(uv[ok, 0], uv[ok, 1], "-", color="white", lw=1.0, alpha=0.8)
                ax[0].scatter(uv[ok, 0], uv[ok, 1], c=np.arange(len(wp))[ok], cmap="autumn_r", s=18,
                              edgecolors="black", linewidths=0.5, zorder=3, vmin=0, vmax=len(wp) - 1)
            lx, ly, lyaw = (float(x) for x in fr["lead_pose_ego"])
            ends = np.array([[lx, ly, 0.0], [lx + 2.0 * math.cos(lyaw), ly + 2.0 * math.sin(lyaw), 0.0]])
            luv, lok = frig.project_vehicle_points(ends)
            luv, lok = np.asarray(luv), np.asarray(lok, bool)
            if lok[0]:
                ax[0].plot(luv[0, 0], luv[0, 1], marker="P", ms=9, color="cyan", mec="black", mew=0.8, zorder=4)
                if lok[1]:
                    ax[0].annotate("", xy=luv[1], xytext=luv[0], zorder=4,
                                   arrowprops=dict(arrowstyle="->", color="cyan", lw=1.5))
            corner_label(ax[0], f"{int(ok.sum())}/{len(wp)} waypoints in view")
        else:
            ax[0].text(0.5, 0.5, f"no camera: {rig}", transform=ax[0].transAxes, ha="center", color="red", fontsize=7)
        ax[1].imshow(_depth_picture(fr["depth_m"]), interpolation="nearest")
        corner_label(ax[1], "depth")
        ax[2].imshow(CLASS_COLOURS[np.clip(fr["cls"], 0, len(CLASS_COLOURS) - 1)], interpolation="nearest")
        corner_label(ax[2], "classes")
        for a in ax:
            a.set_xlim(-0.5, w - 0.5)
            a.set_ylim(h - 0.5, -0.5)
            a.set_xticks([])
            a.set_yticks([])
        acc, steer = (float(x) for x in fr["command_expert"])
        line1 = (f"episode {meta['episode_id']}  frame {i}/{int(meta['n_frames'])}  [{meta['split']}]  "
                 f"{meta['scenario']}  {', '.join(meta['tags'])}  t = {float(fr['t_s']):.2f} s")
        line2 = (f"v_ego {float(fr['ego_speed_mps']):.2f} m/s   v_lead {float(fr['lead_speed_mps']):.2f} m/s   "
                 f"gap {float(fr['gap_m']):.2f} m   e_long {float(fr['e_long_m']):+.2f} m   "
                 f"e_lat {float(fr['e_lat_m']):+.3f} m   expert a {acc:+.2f} m/s², steer {math.degrees(steer):+.1f}°   "
                 f"lead {int(fr['lead_visible_px'])} px")
        ax[0].text(0.0, 1.02, line1 + "\n" + line2, transform=ax[0].transAxes, fontsize=8,
                   va="bottom", ha="left", linespacing=1.3)
    handles = [Patch(color=CLASS_COLOURS[k], label=name) for k, name in enumerate(CLASS_NAMES)]
    handles += [Patch(color=_LEAD_TINT, alpha=0.5, label="lead mask (instance 1)"),
                plt.Line2D([], [], marker="o", color="orange", mec="black", ls="-", label="expert waypoints 0.3 s (yellow) - 3 s (red)"),
                plt.Line2D([], [], marker="P", color="cyan", mec="black", ls="", ms=9, label="lead rear axle + heading")]
    fig.legend(handles=handles, loc="lower left", bbox_to_anchor=(margin / fig_w, 0.1 / fig_h), ncol=6, fontsize=7.5,
               frameon=False)
    cax = fig.add_axes(((margin + 2 * (panel_w + gap) + 0.4) / fig_w, 0.42 / fig_h, (panel_w - 0.8) / fig_w, 0.1 / fig_h))
    ticks = np.array([1, 2, 5, 10, 20, 50, 120])
    cax.imshow(matplotlib.colormaps["turbo"](np.linspace(0, 1, 256))[None, :, :3], aspect="auto",
               extent=(0, 1, 0, 1))
    cax.set_yticks([])
    cax.set_xticks(np.log(ticks) / np.log(120.0), [str(t) for t in ticks], fontsize=7)
    cax.set_xlabel("depth (m, log scale; sky light blue)", fontsize=7, labelpad=1)
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fisheye_follow.data.show", description=__doc__.splitlines()[0])
    ap.add_argument("root")
    ap.add_argument("--out", default=None, help="sample sheet PNG (default: no sheet)")
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    print(json.dumps(dataset_summary(args.root), indent=1, sort_keys=True))
    if args.out:
        print(write_sample_sheet(args.root, args.out, n=args.n, seed=args.seed))
    return 0


if __name__ == "__main__":
    sys.exit(main())
