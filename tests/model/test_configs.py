"""Every shipped config loads; bad configs fail with a clear message."""

from dataclasses import asdict
from pathlib import Path

import pytest

from fisheye_follow.errors import FisheyeFollowError
from fisheye_follow.model.config import config_from_dict, load_config

CONFIG_DIR = Path(__file__).parents[2] / "configs"
SUPERVISOR_DIR = CONFIG_DIR / "supervisor"  # e2e supervisor settings, not training configs (tests/eval)
CONFIGS = sorted(p for p in CONFIG_DIR.rglob("*.yaml") if SUPERVISOR_DIR not in p.parents)


@pytest.mark.parametrize("path", CONFIGS, ids=[str(p.relative_to(CONFIG_DIR)) for p in CONFIGS])
def test_shipped_configs_load(path):
    cfg = load_config(path)
    assert cfg.model.image_size[0] % 32 == 0
    if path.stem == "no_mask":  # from scratch (configs/) and fine-tuned (configs/ablations/)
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
    with pytest.raises(FisheyeFollowError, match="freeze_bn_stats .* needs train.init_from"):
        config_from_dict({"train": {"freeze_bn_stats": True}})
    assert config_from_dict({"train": {"freeze_bn_stats": True, "init_from": "a.pt"}}).train.freeze_bn_stats
    for bad in ([0.0], [0.2, 0.2], [0.5]):  # not after the current frame, twice, the head's own interval
        with pytest.raises(FisheyeFollowError, match="velocity_extra_s"):
            config_from_dict({"model": {"velocity_extra_s": bad}})
    assert config_from_dict({"model": {"velocity_extra_s": [0.2, 0.8]}}).model.velocity_extra_s == (0.2, 0.8)


# what each fine-tuned ablation may change with respect to the control run of the same recipe
ABLATION_CHANGES = {
    "fixed_interval": {"sampler": "fixed"},
    "single_frame": {"sampler": "single", "n_history": 0, "velocity_interval_s": 0.0},
    "no_mask": {"use_mask": False},
}


@pytest.mark.parametrize("name", sorted(ABLATION_CHANGES))
def test_each_ablation_differs_from_its_control_in_its_input_only(name):
    control = load_config(CONFIG_DIR / "ablations" / "dynamic.yaml")
    ablation = load_config(CONFIG_DIR / "ablations" / f"{name}.yaml")
    assert asdict(ablation.train) == asdict(control.train)  # same data, steps, frozen parts, seed
    a, c = asdict(ablation.model), asdict(control.model)
    changed = {k: a[k] for k in a if a[k] != c[k]}
    assert changed == ABLATION_CHANGES[name]
    assert control.model.sampler == "dynamic" and control.model.use_mask
