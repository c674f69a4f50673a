"""The video frame of a network agent: its mask, its plan and, with the trail aid, the path it steered on."""

import numpy as np
import torch

from fisheye_follow.agents.e2e import E2EAgent
from fisheye_follow.camera import default_rig
from fisheye_follow.model.network import FollowNet
from fisheye_follow.runtime.engine import EngineOutput
from fisheye_follow.viz.episode_video import EpisodeVideo
from fisheye_follow.viz.frames import STEER_PATH_RGB, WAYPOINT_RGB


class _Frame:
    def __init__(self, w, h):
        self.rgb = np.full((h, w, 3), 90, np.uint8)


class _Info:
    class ego:
        v_mps = 4.0

    gap_m = 6.0


def _colour_pixels(img, rgb):
    return int(np.all(img == np.asarray(rgb, np.uint8), axis=-1).sum())


def test_the_frame_shows_the_plan_and_the_path_the_car_steered_on(tiny_config, tmp_path):
    torch.manual_seed(0)
    agent = E2EAgent(FollowNet(tiny_config().model, default_rig()))
    w, h = agent.engine.cfg.image_size
    hf, wf = agent.engine.cfg.feature_size
    plan = np.stack([np.linspace(1.0, 10.0, 10), np.zeros(10)], 1)
    agent.last_output = EngineOutput(plan, np.array([10.0, 0.0, 0.0]), 4.0, 0, keep=np.zeros((hf, wf), bool),
                                     bev=np.zeros((64, 64), np.float32))
    video = EpisodeVideo(tmp_path / "v.mp4", agent, rig=default_rig().resized(w, h))
    plain = video.compose(_Frame(w, h), 1.0, _Info())
    assert _colour_pixels(plain, WAYPOINT_RGB) > 0 and _colour_pixels(plain, STEER_PATH_RGB) == 0
    agent.last_steer_path = np.stack([np.linspace(0.0, 10.0, 11), np.full(11, 1.5)], 1)  # 1.5 m to the left
    both = video.compose(_Frame(w, h), 1.0, _Info())
    assert _colour_pixels(both, STEER_PATH_RGB) > 0
    video.close()
