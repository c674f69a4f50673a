"""Training: a tiny overfit, resume equals an uninterrupted run, open-loop metrics, clip batching."""

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from fisheye_follow.camera import default_rig
from fisheye_follow.errors import FisheyeFollowError
from fisheye_follow.model.open_loop import (BEARING_ROWS, GAP_BINS_M, bearing_bin, gap_bin, mask_failures,
                                            open_loop_metrics)
from fisheye_follow.model.network import FollowNet
from fisheye_follow.model.train import forward_batch, load_checkpoint, train
from fisheye_follow.model.train_data import ClipTrainingSet, collate_clips


def test_clip_items_share_images_between_samples(tiny_dataset, tiny_config):
    data = ClipTrainingSet(tiny_dataset, tiny_config(), "train")
    item = data[1]
    m = item["current_idx"].numel()
    n_frames_needed = m * (1 + 3 + 1)  # current + history + velocity partner, if nothing were shared
    assert item["images"].shape[0] < n_frames_needed
    assert item["history_idx"].shape == (m, 3) and item["lead_poses"].shape == (m, 4, 3)
    assert int(item["history_idx"].max()) < item["images"].shape[0]
    batch = collate_clips([data[0], data[1]])
    assert batch["current_idx"].max() < batch["images"].shape[0]
    # the last pose label is the current frame's lead pose in its own frame: ahead of the ego
    assert (batch["lead_poses"][:, -1, 0] > 2.0).all()


def test_clips_carry_the_velocity_heads_extra_frames(tiny_dataset, tiny_config):
    cfg = tiny_config()
    cfg = replace(cfg, model=replace(cfg.model, velocity_extra_s=(0.2, 0.8)))
    data = ClipTrainingSet(tiny_dataset, cfg, "train")
    ep = data.episodes[0]
    assert ep.dt_s == pytest.approx(0.1)
    assert [ep.velocity_extra[k] for k in (0, 5, 12)] == [(0, 0), (3, 0), (10, 4)]  # clamped at the first frame
    item = data[1]
    m = item["current_idx"].numel()
    assert item["velocity_extra_idx"].shape == (m, 2) and item["velocity_extra_rel"].shape == (m, 2, 3)
    batch = collate_clips([data[0], data[1]])
    assert batch["velocity_extra_idx"].max() < batch["images"].shape[0]
    net = FollowNet(cfg.model, default_rig())
    loss, terms, out, _ = forward_batch(net, batch, cfg, use_gt_mask=True)
    assert out["speed"].shape == (batch["current_idx"].numel(),) and torch.isfinite(loss)


def test_tiny_overfit_reduces_the_loss(tiny_dataset, tiny_config, tmp_path):
    cfg = tiny_config(steps=60, lr=3e-3)
    torch.set_num_threads(2)
    train(cfg, tiny_dataset, tmp_path / "run", progress=False)
    rows = [json.loads(l) for l in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    first, last = rows[0], rows[-1]
    assert last["step"] == 60
    assert last["loss_w"] < 0.6 * first["loss_w"] and last["loss"] < 0.7 * first["loss"], (first, last)
    assert (tmp_path / "run" / "metrics.csv").exists() and (tmp_path / "run" / "checkpoint.pt").exists()
    net, ckpt = load_checkpoint(tmp_path / "run" / "checkpoint.pt")
    assert ckpt["step"] == 60
    data = ClipTrainingSet(tiny_dataset, cfg, "train")
    m = open_loop_metrics(net, data, cfg, max_items=2)
    assert {"ade_m", "fde_m", "pose_xy_m", "speed_mps"} <= set(m["all"])
    assert m["all"]["fde_m"] >= m["all"]["ade_m"] * 0.5
    # every sample falls in exactly one gap range
    gaps = [t for t in m if t.startswith("gap ")]
    assert gaps and sum(m[t]["samples"] for t in gaps) == m["all"]["samples"]
    # mask_missed: a mask that keeps no cell misses every image showing the lead, one keeping all none
    net.cfg = replace(net.cfg, mask_threshold=1.01)
    assert open_loop_metrics(net, data, cfg, max_items=2)["all"]["mask_missed"] == 1.0
    net.cfg = replace(net.cfg, mask_threshold=0.0)
    kept_all = open_loop_metrics(net, data, cfg, max_items=2)["all"]
    assert kept_all["mask_missed"] == 0.0 and kept_all["mask_elsewhere"] == 0.0


def test_gap_ranges_of_the_open_loop_rows():
    # ego rear axle to its front bumper 3.6 m, lead rear bumper to its rear axle 0.85 m
    assert gap_bin((4.45 + 3.0, 0.0)) == "gap 2-3.5 m"
    assert gap_bin((4.45 + 1.0, 0.0)) == "gap 0-2 m"
    assert gap_bin((0.0, 4.45 + 6.0)) == "gap 5-8 m"
    assert gap_bin((4.45 + 30.0, 0.0)) == f"gap >{GAP_BINS_M[-1]:g} m"


def test_mask_failures_tell_a_missed_lead_from_one_lifted_elsewhere():
    lead = torch.zeros(4, 3, 5, dtype=torch.bool)
    lead[:3, 1, 1] = True  # images 0-2 show the lead at one cell; image 3 does not
    keep = torch.zeros_like(lead)
    keep[0, 1, 1] = keep[0, 2, 4] = True  # on the lead (and a stray cell): neither failure
    keep[2, 0, 4] = True  # only elsewhere
    keep[3, 0, 0] = True  # no lead in view: not counted
    shown, missed, elsewhere = mask_failures(keep, lead)
    assert shown.tolist() == [True, True, True, False]
    assert missed.tolist() == [False, True, False, False]
    assert elsewhere.tolist() == [False, False, True, False]


def test_bearing_ranges_of_the_open_loop_rows():
    assert bearing_bin((10.0, 0.5)) is None  # near the axis: no bearing row
    assert bearing_bin((10.0, -3.0)) == BEARING_ROWS[0]  # 16.7 deg to the right
    assert bearing_bin((5.0, 5.0)) == BEARING_ROWS[1]  # 45 deg
    assert bearing_bin((-1.0, 2.0)) == BEARING_ROWS[1]  # behind the axle, beside the car


def test_open_loop_command_prints_the_rows_and_writes_json(tiny_dataset, tiny_config, tmp_path, capsys):
    from fisheye_follow.cli import main

    cfg = tiny_config(steps=1)
    train(cfg, tiny_dataset, tmp_path / "run", progress=False)
    out = tmp_path / "ol.json"
    assert main(["open-loop", "--checkpoint", str(tmp_path / "run" / "checkpoint.pt"), "--data", str(tiny_dataset),
                 "--split", "train", "--clips", "2", "--out", str(out)]) == 0
    table = capsys.readouterr().out
    saved = json.loads(out.read_text())
    assert saved["split"] == "train" and saved["all"]["samples"] > 0
    lines = table.splitlines()
    assert lines[2].startswith("| all |")
    gap_lines = [l for l in lines if l.startswith("| gap ")]
    assert len(gap_lines) == len([t for t in saved if t.startswith("gap ")]) > 0
    assert lines.index(gap_lines[0]) == 3  # the gap ranges follow the overall row, before the tags


def test_resume_gives_the_same_result_as_an_uninterrupted_run(tiny_dataset, tiny_config, tmp_path):
    cfg = tiny_config(steps=6, checkpoint_every=3, log_every=1)
    train(cfg, tiny_dataset, tmp_path / "straight", progress=False)
    train(cfg, tiny_dataset, tmp_path / "split", progress=False, max_steps=3)
    with pytest.raises(FisheyeFollowError, match="--resume"):
        train(cfg, tiny_dataset, tmp_path / "split", progress=False)
    train(cfg, tiny_dataset, tmp_path / "split", progress=False, resume=True)
    a = torch.load(tmp_path / "straight" / "checkpoint.pt", weights_only=False)["model"]
    b = torch.load(tmp_path / "split" / "checkpoint.pt", weights_only=False)["model"]
    for k in a:
        torch.testing.assert_close(a[k], b[k], rtol=0, atol=0, msg=k)


def test_broken_checkpoint_is_a_clear_error(tmp_path):
    p = tmp_path / "bad.pt"
    p.write_bytes(b"not a checkpoint")
    with pytest.raises(FisheyeFollowError, match="not a readable checkpoint"):
        load_checkpoint(p)


def test_two_gloo_processes_train_in_sync(tiny_dataset, tmp_path):
    """torchrun-style DistributedDataParallel on the CPU: both ranks end with identical weights."""
    script = tmp_path / "ddp.py"
    script.write_text(f"""
import json, os, sys, torch
sys.path.insert(0, {str(Path(__file__).parent.parent)!r})
from conftest import tiny_config
from fisheye_follow.model.train import train
torch.set_num_threads(1)
rank = os.environ["RANK"]
res = train(tiny_config(steps=3, log_every=1), {str(tiny_dataset)!r}, {str(tmp_path / "ddp")!r}, progress=False)
open({str(tmp_path)!r} + "/rank" + rank + ".json", "w").write(json.dumps(res))
""")
    env = {**os.environ, "MASTER_ADDR": "127.0.0.1", "MASTER_PORT": "29533", "WORLD_SIZE": "2"}
    procs = [subprocess.Popen([sys.executable, str(script)], env={**env, "RANK": str(r), "LOCAL_RANK": str(r)})
             for r in range(2)]
    assert [p.wait(timeout=240) for p in procs] == [0, 0]
    r0, r1 = (json.loads((tmp_path / f"rank{r}.json").read_text()) for r in range(2))
    assert r0["step"] == r1["step"] == 3
    assert r0["weights_checksum"] == pytest.approx(r1["weights_checksum"], rel=1e-9, abs=1e-6)
    # rank 0 alone writes the run's files
    assert (tmp_path / "ddp" / "checkpoint.pt").exists() and len((tmp_path / "ddp" / "metrics.csv").read_text().splitlines()) == 4
    # and the ranks did different work: their losses differ (each took its own clips)
    assert r0["loss"] != r1["loss"]


def test_init_from_and_train_only_train_just_the_named_parts(tiny_dataset, tiny_config, tmp_path):
    train(tiny_config(steps=2), tiny_dataset, tmp_path / "stage1", progress=False)
    src = tmp_path / "stage1" / "checkpoint.pt"
    cfg = tiny_config(steps=4, init_from=str(src), train_only=["plan_in", "planner", "plan_out", "ego_motion_in"])
    cfg = replace(cfg, model=replace(cfg.model, planner_ego_motion=True))
    train(cfg, tiny_dataset, tmp_path / "stage2", progress=False)
    a, _ = load_checkpoint(src)
    b, _ = load_checkpoint(tmp_path / "stage2" / "checkpoint.pt")
    sa, sb = a.state_dict(), b.state_dict()
    for k, v in sa.items():
        trained = k.startswith(("plan_in", "planner", "plan_out"))
        if "running" in k or "num_batches" in k:
            assert torch.equal(v, sb[k]), k  # frozen batch norms keep their statistics
        elif not trained:
            assert torch.equal(v, sb[k]), k
    assert any(not torch.equal(sa[k], sb[k]) for k in sa if k.startswith("plan_out"))
    assert any(k.startswith("ego_motion_in") for k in sb)
    with pytest.raises(FisheyeFollowError, match="matches no parameter"):
        train(tiny_config(steps=1, train_only=["nothing"]), tiny_dataset, tmp_path / "bad", progress=False)


def test_freeze_bn_stats_trains_every_weight_and_keeps_every_running_statistic(tiny_dataset, tiny_config, tmp_path):
    train(tiny_config(steps=2), tiny_dataset, tmp_path / "stage1", progress=False)
    src = tmp_path / "stage1" / "checkpoint.pt"
    for freeze, run in ((True, "frozen"), (False, "free")):
        train(tiny_config(steps=3, init_from=str(src), freeze_bn_stats=freeze), tiny_dataset, tmp_path / run,
              progress=False)
    sa = load_checkpoint(src)[0].state_dict()
    frozen, free = (load_checkpoint(tmp_path / r / "checkpoint.pt")[0].state_dict() for r in ("frozen", "free"))
    stats = [k for k in sa if k.endswith(("running_mean", "running_var"))]
    assert stats and any(k.startswith("backbone.") for k in stats)
    assert all(torch.equal(sa[k], frozen[k]) for k in stats)
    assert not all(torch.equal(sa[k], free[k]) for k in stats)  # without it training moves them
    # the BatchNorm scales and the convolutions still train
    bn_weights = [k[: -len("running_mean")] + "weight" for k in stats if k.endswith("running_mean")]
    assert any(not torch.equal(sa[k], frozen[k]) for k in bn_weights)
    assert any(not torch.equal(sa[k], frozen[k]) for k in sa if k.startswith("backbone.") and k.endswith("conv.weight"))


def test_released_weights_are_fp16_and_load_back_within_rounding(tiny_dataset, tiny_config, tmp_path, capsys):
    from fisheye_follow.cli import main

    train(tiny_config(steps=1), tiny_dataset, tmp_path / "run", progress=False)
    src, out = tmp_path / "run" / "checkpoint.pt", tmp_path / "weights.pt"
    assert main(["release", "--checkpoint", str(src), "--out", str(out)]) == 0
    raw = torch.load(out, weights_only=False)
    assert "optimizer" not in raw and all(v.dtype == torch.float16 for v in raw["model"].values()
                                          if v.is_floating_point())
    a, _ = load_checkpoint(src)
    b, _ = load_checkpoint(out)
    for k, v in a.state_dict().items():
        if v.is_floating_point():
            assert torch.allclose(v, b.state_dict()[k], rtol=1e-3, atol=1e-4), k
    assert out.stat().st_size < src.stat().st_size / 2
    assert main(["release", "--checkpoint", str(tmp_path / "missing.pt"), "--out", str(out)]) == 2


def test_lead_fraction_is_the_lead_share_of_each_feature_cell():
    from fisheye_follow.model.train_data import lead_fraction

    instance = np.zeros((8, 8), np.uint16)
    instance[:4, :4] = 1  # the lead fills the top-left cell
    instance[4:6, 4:8] = 1  # and half of the bottom-right one
    instance[0, 4:8] = 7  # another instance is not the lead
    frac = lead_fraction(instance, (2, 2))
    assert frac.dtype == np.float32 and frac.shape == (2, 2)
    np.testing.assert_allclose(frac, [[1.0, 0.0], [0.0, 0.5]])
