"""A video of a closed-loop episode: what the agent saw, what it kept, what it planned.

One row per frame, three panels of the camera's size:

1. the fisheye image with the lead mask (the network's binarised mask for network agents, the
   ground truth for the others) and the planned waypoints projected onto the road;
2. the history frames the dynamic sampler picked for this step (network agents), or the depth
   ground truth (the others);
3. the masked BEV feature map the fusion saw (forward up, 0.5 m cells) with the waypoints and the
   predicted lead pose, or the top-down ground-truth situation for the others.

Use it as ``run_episode(..., render=True, frame_callback=EpisodeVideo(path, agent))``.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ..protocol import DT_S
from .frames import STEER_PATH_RGB, VideoWriter, WAYPOINT_RGB, depth_colour, draw_waypoints, grid, label, mask_overlay

LEAD_RGB = (242, 194, 0)


def bev_panel(bev_abs: np.ndarray | None, grid_spec, size_wh: tuple[int, int], waypoints=None, lead_pose=None,
              lead_xy=None) -> np.ndarray:
    """``bev_abs (NX, NY)`` (x forward, y left) drawn forward-up, left-left, in a ``size_wh`` panel.

    ``waypoints (K, 2)``, ``lead_pose (3,)`` and ``lead_xy (2,)`` are in the ego frame (metres)."""
    w, h = size_wh
    nx, ny = grid_spec.nx, grid_spec.ny
    if bev_abs is None:
        img = np.zeros((nx, ny), np.uint8)
    else:
        v = np.log1p(np.abs(np.asarray(bev_abs, np.float32)))
        top = float(v.max())
        img = (255 * v / top).astype(np.uint8) if top > 0 else np.zeros_like(v, np.uint8)
    img = cv2.applyColorMap(img[::-1, ::-1].copy(), cv2.COLORMAP_INFERNO)[..., ::-1]
    side = min(w, h)
    scale = side / max(nx, ny)
    img = cv2.resize(img, (int(round(ny * scale)), int(round(nx * scale))), interpolation=cv2.INTER_NEAREST)

    def px(x_m, y_m):
        col = (grid_spec.y_max - y_m) / grid_spec.cell_m * scale
        row = (grid_spec.x_max - x_m) / grid_spec.cell_m * scale
        return int(round(col)), int(round(row))

    # the ego car's rear axle, a 5 m ring grid every 10 m
    cv2.circle(img, px(0.0, 0.0), 3, (255, 255, 255), -1)
    for r in (10, 20, 30):
        cv2.circle(img, px(0.0, 0.0), int(r / grid_spec.cell_m * scale), (70, 70, 70), 1)
    if waypoints is not None:
        pts = [px(x, y) for x, y in np.asarray(waypoints)]
        for a, b in zip([px(0.0, 0.0)] + pts[:-1], pts):
            cv2.line(img, a, b, WAYPOINT_RGB, 1, cv2.LINE_AA)
        for p in pts:
            cv2.circle(img, p, 2, WAYPOINT_RGB, -1)
    if lead_pose is not None:
        x, y, yaw = (float(v) for v in lead_pose)
        tip = px(x + 2.0 * np.cos(yaw), y + 2.0 * np.sin(yaw))
        cv2.arrowedLine(img, px(x, y), tip, LEAD_RGB, 2, cv2.LINE_AA, tipLength=0.4)
    if lead_xy is not None:
        cv2.drawMarker(img, px(*lead_xy), (255, 255, 255), cv2.MARKER_CROSS, 8, 1)
    out = np.full((h, w, 3), 20, np.uint8)
    y0, x0 = (h - img.shape[0]) // 2, (w - img.shape[1]) // 2
    out[y0:y0 + img.shape[0], x0:x0 + img.shape[1]] = img
    return out


def _history_panel(thumbs: list[tuple[np.ndarray, str]], size_wh) -> np.ndarray:
    w, h = size_wh
    out = np.full((h, w, 3), 20, np.uint8)
    tw, th = w // 2, h // 2
    for k, (img, text) in enumerate(thumbs[:4]):
        r, c = divmod(k, 2)
        out[r * th:(r + 1) * th, c * tw:(c + 1) * tw] = label(cv2.resize(img, (tw, th), interpolation=cv2.INTER_AREA),
                                                              text, 0.35)
    return out


class EpisodeVideo:
    """``frame_callback`` for :func:`fisheye_follow.eval.closed_loop.run_episode` writing an MP4.

    ``rig``: the rig of the rendered images (default: the simulation's own). Only the first
    ``max_s`` seconds are written (a long drive at 20 Hz makes a large file)."""

    def __init__(self, path, agent, rig=None, max_s: float = 30.0, fps: float = 1.0 / DT_S):
        self.path = Path(path)
        self.agent = agent
        self.rig = rig
        self.max_frames = int(round(max_s / DT_S))
        self.writer = VideoWriter(self.path, fps)
        self.prev = None  # (frame, t_s, gap) of the image the agent acted on in this step
        self.thumbs: dict[int, tuple[np.ndarray, float]] = {}
        self.frames = 0

    def __call__(self, sim, obs, info) -> None:
        if self.frames >= self.max_frames:
            self.prev = None
            return
        if self.rig is None:
            self.rig = sim.rig
        prev, self.prev = self.prev, (info.frame, info.t_s, info)
        if prev is None or prev[0] is None:
            return
        frame, t_s, info_then = prev
        self.writer.write(self.compose(frame, t_s, info_then))
        self.frames += 1

    def compose(self, frame, t_s: float, info) -> np.ndarray:
        h, w = frame.rgb.shape[:2]
        out = getattr(self.agent, "last_output", None)
        engine = getattr(self.agent, "engine", None)
        text = f"{self.agent.name} t={t_s:.1f}s v={info.ego.v_mps:.1f}m/s gap={info.gap_m:.1f}m"
        if out is not None and engine is not None:
            keep = out.keep if out.keep is not None else np.zeros((1, 1), bool)
            mask = cv2.resize(keep.astype(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST)
            view = mask_overlay(frame.rgb, mask)
            steer_path = getattr(self.agent, "last_steer_path", None)
            if steer_path is not None:
                view = draw_waypoints(view, self.rig, steer_path, colour=STEER_PATH_RGB, radius=2)
            if out.waypoints is not None:
                view = draw_waypoints(view, self.rig, out.waypoints)
            fid = engine.frame_id
            self.thumbs.setdefault(fid, (cv2.resize(frame.rgb, (w // 2, h // 2), interpolation=cv2.INTER_AREA), t_s))
            for k in [k for k in self.thumbs if k not in engine.cache]:
                del self.thumbs[k]
            hist = [(self.thumbs[i][0], f"history t-{t_s - self.thumbs[i][1]:.2f}s")
                    for i in out.history_ids if i in self.thumbs and i != fid]
            second = _history_panel(hist or [(np.zeros_like(frame.rgb), "no history yet")], (w, h))
            from ..model.geometry import BevGrid

            m = engine.cfg  # the grid of the network's config (an onnxruntime engine has no torch net)
            bev_grid = BevGrid(m.bev_x_m[0], m.bev_x_m[1], m.bev_y_m[0], m.bev_y_m[1], m.bev_cell_m)
            third = bev_panel(out.bev, bev_grid, (w, h), out.waypoints, out.lead_pose)
            third = label(third, f"masked BEV, lead {out.mask_cells} cells")
        else:
            view = mask_overlay(frame.rgb, frame.lead_mask)
            second = label(depth_colour(frame.depth_m), "depth (ground truth)")
            from ..model.geometry import BevGrid
            from ..sim.odometry import inverse_transform_points

            ego = info.ego
            lead_xy = inverse_transform_points((ego.x_m, ego.y_m, ego.yaw_rad), [[info.lead.x_m, info.lead.y_m]])[0]
            third = label(bev_panel(None, BevGrid(), (w, h), lead_xy=lead_xy), "lead in the ego frame (truth)")
        return grid([[label(view, text), second, third]])

    def close(self) -> Path:
        self.writer.close()
        return self.path
