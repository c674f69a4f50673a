"""Every shipped config loads; bad configs fail with a clear message."""

from pathlib import Path

import pytest

from fisheye_follow.errors import FisheyeFollowError
from fisheye_follow.model.config import config_from_dict, load_config

CONFIGS = sorted((Path(__file__).parents[2] / "configs").glob("*.yaml"))


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_shipped_configs_load(path):
    cfg = load_config(path)
    assert cfg.model.image_size[0] % 32 == 0
    if path.stem == "no_mask":
        assert cfg.model.use_mask is False
    if path.stem == "single_frame":
        assert cfg.model.sampler == "single"


def test_config_errors_are_clear(tmp_path):
    with pytest.raises(FisheyeFollowError, match="unknown keys \\['imagesize'\\]"):
        config_from_dict({"model": {"imagesize": [256, 160]}})
    with pytest.raises(FisheyeFollowError, match="multiples of 32"):
        config_from_dict({"model": {"image_size": [250, 160]}})
    with pytest.raises(FisheyeFollowError, match="expected a number"):
        config_from_dict({"train": {"lr": "fast"}})
    with pytest.raises(FisheyeFollowError, match="not found"):
        load_config(tmp_path / "nope.yaml")
