"""make_agent labels a network with an ablation only when it was trained as that ablation."""

import pytest

from fisheye_follow.errors import FisheyeFollowError
from fisheye_follow.eval.benchmark import make_agent

from conftest import tiny_checkpoint


def _checkpoint(tmp_path, **model):
    return tiny_checkpoint(tmp_path / "c.pt", **model)


@pytest.mark.parametrize("name, model", [("no-mask", {"use_mask": False}), ("fixed-interval", {"sampler": "fixed"}),
                                         ("single-frame", {"sampler": "single", "n_history": 0})])
def test_an_ablation_agent_needs_a_network_trained_as_that_ablation(tmp_path, name, model):
    ckpt = _checkpoint(tmp_path, **model)
    assert make_agent(name, ckpt, supervisor=False).name == name
    with pytest.raises(FisheyeFollowError, match="pick the agent that matches it"):
        make_agent("e2e", ckpt, supervisor=False)  # an ablation's network must not appear in the tables as e2e


def test_the_supervisor_refuses_a_network_that_lifts_every_cell(tmp_path):
    """Its geometric range is the nearest road under the lifted cells: with every cell lifted that
    is the road under the bonnet, and the car would never move."""
    ckpt = _checkpoint(tmp_path, use_mask=False)
    with pytest.raises(FisheyeFollowError, match="--no-supervisor"):
        make_agent("no-mask", ckpt)
    assert make_agent("fixed-interval", _checkpoint(tmp_path, sampler="fixed")).sup.enabled


def test_the_full_network_is_not_an_ablation(tmp_path):
    ckpt = _checkpoint(tmp_path)
    assert make_agent("e2e", ckpt).name == "e2e"
    for name in ("no-mask", "fixed-interval", "single-frame"):
        with pytest.raises(FisheyeFollowError, match=f"agent {name}: checkpoint .* was trained with"):
            make_agent(name, ckpt)


def test_evaluate_takes_the_no_mask_network_only_without_the_supervisor(tmp_path, capsys):
    from fisheye_follow.cli import main

    ckpt = _checkpoint(tmp_path, use_mask=False)
    args = ["evaluate", "--agent", "no-mask", "--checkpoint", str(ckpt), "--scenarios", "nope", "--seeds", "1",
            "--out", str(tmp_path / "ev")]
    assert main(args) == 2
    assert "--no-supervisor" in capsys.readouterr().err
    assert main(args + ["--no-supervisor"]) == 2  # past the agent check: fails on the scenario name
    assert "unknown scenario 'nope'" in capsys.readouterr().err
