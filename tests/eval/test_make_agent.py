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


def _record_evaluate(monkeypatch) -> dict:
    """Replace the benchmark run by one that records the agent's supervisor and the run identity
    (in the returned dict) and writes an empty table."""
    import fisheye_follow.eval.benchmark as bench

    seen = {}

    def fake_evaluate(make, scenarios, seeds, out, **kw):
        seen.update(sup=make().sup, identity=kw["identity"])
        out.mkdir(parents=True, exist_ok=True)
        (out / "tables.md").write_text("| t |\n")
        return {"runs": [{"collision": None}]}

    monkeypatch.setattr(bench, "evaluate", fake_evaluate)
    return seen


def test_a_supervisor_config_file_sets_the_e2e_supervisor_and_the_run_identity(monkeypatch, tmp_path, capsys):
    from fisheye_follow.cli import main

    ckpt = _checkpoint(tmp_path)
    cfg = tmp_path / "sup.yaml"
    cfg.write_text("headway_gap_m: 4\nrange_substride: 2\nrange_rate_weighted: true\n")
    seen = _record_evaluate(monkeypatch)
    base = ["evaluate", "--agent", "e2e", "--checkpoint", str(ckpt), "--out", str(tmp_path / "e")]
    assert main(base + ["--supervisor-config", str(cfg)]) == 0
    assert seen["sup"].enabled and seen["sup"].headway_gap_m == 4.0 and seen["sup"].range_substride == 2
    assert seen["sup"].min_gap_m == 2.0  # the rest keeps its defaults
    assert seen["identity"]["supervisor_config"] == {"headway_gap_m": 4.0, "range_substride": 2,
                                                     "range_rate_weighted": True}
    assert main(base) == 0
    assert "supervisor_config" not in seen["identity"]  # the default keeps the identity of older runs
    assert main(base + ["--supervisor-config", str(cfg), "--no-supervisor"]) == 2
    assert "contradict" in capsys.readouterr().err


@pytest.mark.parametrize("text, match", [("headway_gap: 4.0\n", "unknown: \\['headway_gap'\\]"),
                                         ("enabled: false\n", "unknown: \\['enabled'\\]"),
                                         ("min_gap_m: near\n", "min_gap_m must be a number"),
                                         ("range_substride: 1.5\n", "range_substride must be an integer"),
                                         ("range_rate_weighted: 1\n", "range_rate_weighted must be true or false"),
                                         ("lift_blob: biggest\n", "lift_blob must be one of all, largest, tracked"),
                                         ("lift_blob: true\n", "lift_blob must be one of"),
                                         ("- 1\n", "expected a mapping")])
def test_a_bad_supervisor_config_file_is_an_error(tmp_path, text, match):
    from fisheye_follow.agents.e2e import load_supervisor_config

    path = tmp_path / "sup.yaml"
    path.write_text(text)
    with pytest.raises(FisheyeFollowError, match=match):
        load_supervisor_config(path)
    with pytest.raises(FisheyeFollowError, match="No such file"):
        load_supervisor_config(tmp_path / "missing.yaml")


def test_the_shipped_supervisor_configs_load():
    from pathlib import Path

    from fisheye_follow.agents.e2e import load_supervisor_config, supervisor_changes

    files = sorted((Path(__file__).parents[2] / "configs" / "supervisor").glob("*.yaml"))
    assert files
    for f in files:  # each one changes something (a file that matched the defaults would measure nothing)
        assert supervisor_changes(load_supervisor_config(f)), f.name


def test_the_shipped_files_carry_the_settings_their_configs_name():
    """The README's numbers are measured with the settings each released file records: the shipped
    file with ``engine_history.yaml``, the four shipped before it with ``pose_refit.yaml``, ``tracked_blob.yaml``,
    ``near_range_rate.yaml`` and ``standstill_hold.yaml``. A config edited without a new release (or a release without
    ``--supervisor-config``) fails here."""
    from pathlib import Path

    from fisheye_follow.agents.e2e import checkpoint_supervisor, load_supervisor_config
    from fisheye_follow.model.shipped import SHIPPED_CHECKPOINT

    root = Path(__file__).parents[2]
    for ckpt, config in ((SHIPPED_CHECKPOINT, "engine_history.yaml"),
                         (root / "weights" / "follownet_pose1.pt", "pose_refit.yaml"),
                         (root / "weights" / "follownet_vel8.pt", "tracked_blob.yaml"),
                         (root / "weights" / "follownet_full13.pt", "near_range_rate.yaml"),
                         (root / "weights" / "follownet_full10.pt", "standstill_hold.yaml")):
        assert checkpoint_supervisor(ckpt) == load_supervisor_config(root / "configs" / "supervisor" / config), ckpt.name


def test_a_released_checkpoint_carries_the_supervisor_it_was_measured_with(tmp_path, capsys):
    """``release --supervisor-config`` records the fields; agents built on the file run with them,
    ``--supervisor-config`` replaces single fields of them, ``--no-supervisor`` turns it off, and a
    checkpoint that records none gets the defaults."""
    from fisheye_follow.agents.e2e import SupervisorConfig, checkpoint_supervisor
    from fisheye_follow.cli import main

    ckpt = _checkpoint(tmp_path)
    cfg = tmp_path / "sup.yaml"
    cfg.write_text("gap_growth_mps: 3.0\ngeometric_agree_fraction: 0.5\n")
    released = tmp_path / "released.pt"
    assert main(["release", "--checkpoint", str(ckpt), "--out", str(released), "--supervisor-config", str(cfg)]) == 0
    assert "supervisor {'gap_growth_mps': 3.0, 'geometric_agree_fraction': 0.5}" in capsys.readouterr().out
    assert checkpoint_supervisor(ckpt) == SupervisorConfig()
    own = checkpoint_supervisor(released)
    assert (own.gap_growth_mps, own.geometric_agree_fraction, own.min_gap_m) == (3.0, 0.5, 2.0)

    assert make_agent("e2e", released).sup == own
    assert make_agent("multi-stage", released).sup == own
    assert not make_agent("e2e", released, supervisor=False).sup.enabled
    over = make_agent("e2e", released, supervisor={"headway_gap_m": 4.0}).sup
    assert (over.headway_gap_m, over.gap_growth_mps, over.geometric_agree_fraction) == (4.0, 3.0, 0.5)
    assert make_agent("e2e", released, supervisor=SupervisorConfig()).sup == SupervisorConfig()


def test_evaluate_names_a_released_checkpoints_supervisor_in_the_run_identity(monkeypatch, tmp_path, capsys):
    """Resumed runs must not mix a checkpoint run with its own supervisor and one with the defaults; a
    file over the checkpoint's settings says which of them it leaves, and ``--supervisor-base defaults``
    runs the file's settings alone."""
    from fisheye_follow.cli import main
    from fisheye_follow.model.train import release_weights

    released = release_weights(_checkpoint(tmp_path), tmp_path / "released.pt", supervisor={"gap_growth_mps": 3.0})
    seen = _record_evaluate(monkeypatch)
    base = ["evaluate", "--agent", "e2e", "--checkpoint", str(released), "--out", str(tmp_path / "e")]
    assert main(base) == 0
    assert seen["sup"].gap_growth_mps == 3.0 and seen["identity"]["supervisor_config"] == {"gap_growth_mps": 3.0}
    cfg = tmp_path / "sup.yaml"
    cfg.write_text("headway_gap_m: 4\n")
    assert main(base + ["--supervisor-config", str(cfg)]) == 0
    assert seen["identity"]["supervisor_config"] == {"gap_growth_mps": 3.0, "headway_gap_m": 4.0}
    assert "leaves 1 of the settings" in capsys.readouterr().err  # gap_growth_mps, kept from the release
    assert main(base + ["--supervisor-config", str(cfg), "--supervisor-base", "defaults"]) == 0
    assert seen["identity"]["supervisor_config"] == {"headway_gap_m": 4.0} and seen["sup"].gap_growth_mps != 3.0
    assert "leaves" not in capsys.readouterr().err
    cfg.write_text("headway_gap_m: 4\ngap_growth_mps: 2.0\n")  # a file that sets every field the release did
    assert main(base + ["--supervisor-config", str(cfg)]) == 0
    assert seen["sup"].gap_growth_mps == 2.0 and "leaves" not in capsys.readouterr().err
    assert main(base + ["--no-supervisor"]) == 0
    assert "supervisor_config" not in seen["identity"] and not seen["sup"].enabled


def test_a_release_of_a_release_keeps_the_weights_and_their_run_and_records_the_new_settings(tmp_path):
    import torch

    from fisheye_follow.agents.e2e import checkpoint_supervisor
    from fisheye_follow.model.train import release_weights

    ckpt = _checkpoint(tmp_path)
    first = release_weights(ckpt, tmp_path / "first.pt", supervisor={"gap_growth_mps": 3.0})
    second = release_weights(first, tmp_path / "second.pt", supervisor={"gap_growth_mps": 3.0, "policy_blend": 0.5})
    a, b = (torch.load(p, map_location="cpu", weights_only=False) for p in (first, second))
    assert a["model"].keys() == b["model"].keys()
    assert all(torch.equal(a["model"][k], b["model"][k]) for k in a["model"])  # fp16 to fp32 and back: exact
    assert a["released_from"] == b["released_from"] == str(ckpt)
    assert checkpoint_supervisor(second).policy_blend == 0.5 and checkpoint_supervisor(first).policy_blend == 0.0


def test_the_onnxruntime_backend_runs_the_shipped_network_when_no_checkpoint_is_given(monkeypatch, capsys, tmp_path):
    import fisheye_follow.runtime.export as export
    from fisheye_follow.cli import main
    from fisheye_follow.model.shipped import SHIPPED_CHECKPOINT

    seen = []

    def fake_ensure_onnx(checkpoint, onnx_dir=None, **kw):
        seen.append(checkpoint)
        raise FisheyeFollowError("stop here")

    monkeypatch.setattr(export, "ensure_onnx", fake_ensure_onnx)
    for agent in ("e2e", "multi-stage"):
        assert main(["evaluate", "--agent", agent, "--backend", "onnxruntime", "--out", str(tmp_path)]) == 2
    assert seen == [SHIPPED_CHECKPOINT, SHIPPED_CHECKPOINT]
    assert main(["evaluate", "--agent", "fixed-interval", "--backend", "onnxruntime", "--out", str(tmp_path)]) == 2
    assert "--backend onnxruntime needs --checkpoint" in capsys.readouterr().err
