"""Shared fixtures: a tiny network config and a tiny generated dataset (one per session)."""

import os

os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(os.path.dirname(__file__), "..", ".numba_cache"))

import pytest  # noqa: E402

from fisheye_follow.data.generate import GenerateConfig, generate_dataset  # noqa: E402
from fisheye_follow.model.config import config_from_dict  # noqa: E402

TINY_MODEL = {"image_size": [128, 96], "feature_channels": 16, "bev_x_m": [-4.0, 20.0], "bev_y_m": [-12.0, 12.0],
              "bev_cell_m": 1.0, "bev_channels": 8, "frame_embedding": 64, "fusion_hidden": 64,
              "planner_hidden": 32, "depth_bins": 24, "depth_step_m": 1.0}
TINY_TRAIN = {"steps": 40, "batch_clips": 2, "clip_current": 3, "lr": 2e-3, "warmup_steps": 5, "workers": 0,
              "log_every": 5, "checkpoint_every": 1000, "eval_every": 1000, "gt_mask_steps": 1000}


def tiny_config(**train):
    return config_from_dict({"model": dict(TINY_MODEL), "train": {**TINY_TRAIN, **train}})


def tiny_checkpoint(path, **model):
    """A randomly initialised tiny network (seed 0) saved as a checkpoint at ``path``, with ``model``
    overriding :data:`TINY_MODEL`; returns the path."""
    import torch

    from fisheye_follow.camera import default_rig
    from fisheye_follow.model.config import Config
    from fisheye_follow.model.network import FollowNet
    from fisheye_follow.model.train import save_checkpoint

    torch.manual_seed(0)
    net = FollowNet(config_from_dict({"model": {**TINY_MODEL, **model}}).model, default_rig())
    return save_checkpoint(path, net, None, None, 0, Config(model=net.cfg))


@pytest.fixture(name="tiny_config")
def tiny_config_fixture():
    """The factory: ``tiny_config(**train_overrides) -> Config``."""
    return tiny_config


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory):
    """Three short episodes at 128 x 96 (one of them in the test split: the split is by hash)."""
    root = tmp_path_factory.mktemp("tiny_ds")
    cfg = GenerateConfig(frames=54, frames_per_episode=18, image_size=(128, 96), seed=3, test_fraction=0.34)
    generate_dataset(root, cfg, workers=1, progress=False)
    return root
