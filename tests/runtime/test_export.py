"""ONNX export: the dense pooling equals the masked one, both graphs match PyTorch on the engine's
own inputs, the streaming engine gives the same plans on onnxruntime, and the CLI's errors.

Tolerances: pooling 1e-5 (same sums in another order); ONNX against PyTorch 1e-4 absolute on every
output (observed: below 1e-6); engine waypoints on onnxruntime against PyTorch 1e-4 m.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import torch

pytest.importorskip("onnxruntime")

from fisheye_follow.camera import default_rig  # noqa: E402
from fisheye_follow.cli import main  # noqa: E402
from fisheye_follow.model.config import config_from_dict  # noqa: E402
from fisheye_follow.model.geometry import masked_voxel_pool  # noqa: E402
from fisheye_follow.model.mask_blob import keep_largest_blob, largest_blob  # noqa: E402
from fisheye_follow.model.network import FollowNet  # noqa: E402
from fisheye_follow.model.train import save_checkpoint  # noqa: E402
from fisheye_follow.runtime.engine import StreamingEngine  # noqa: E402
from fisheye_follow.runtime.export import OrtBackend, dense_voxel_pool, export_onnx  # noqa: E402

TINY = {"image_size": [128, 96], "feature_channels": 16, "bev_x_m": [-4.0, 20.0], "bev_y_m": [-12.0, 12.0],
        "bev_cell_m": 1.0, "bev_channels": 8, "frame_embedding": 64, "fusion_hidden": 64, "planner_hidden": 32,
        "depth_bins": 24, "depth_step_m": 1.0, "sampler_sigma_m": 0.5}
PARITY_ATOL = 1e-4
LEAD_AHEAD_M = 8.0


def frames(n, seed=0):
    rng = np.random.default_rng(seed)
    base = rng.integers(40, 200, (96, 128, 3)).astype(np.uint8)
    for k in range(n):
        yield np.roll(base, 3 * k, axis=1), 0.05 * k, (0.25 * k, 0.01 * k, 0.002 * k)


def make_net(**model):
    """A random tiny network whose mask keeps a good part (a quarter or more) of the lens cells of the
    test frames, so the parity is not checked on an all-zero BEV. The mask head's last layer is scaled to logits of
    standard deviation 2 (a random head gives ~1e-3), and the threshold is put in the widest gap
    between the middle half of the test frames' logits: no cell sits on it, where a 1e-5 difference
    between the runtimes would flip it (export_onnx reports such flips; here they would only be noise)."""
    torch.manual_seed(0)
    net = FollowNet(config_from_dict({"model": {**TINY, **model}}).model, default_rig()).eval()
    x = torch.stack([torch.from_numpy(img).permute(2, 0, 1).float() / 255
                     for seed in (0, 5) for img, _, _ in frames(12, seed)])
    head = net.mask_head[-1]
    with torch.no_grad():
        logits = lambda: net.encode_frame(x)["mask_logits"][:, net.cell_valid].flatten().sort().values  # noqa: E731
        head.weight *= 2.0 / logits().std()
        v = logits()
        mid = v[len(v) // 4: 3 * len(v) // 4]
        i = int((mid[1:] - mid[:-1]).argmax())
        head.bias -= (mid[i] + mid[i + 1]) / 2  # threshold 0.5: logit 0
    return net


def stand_in_lead(eng, pose):
    # an untrained network's lead estimate is noise: a lead 8 m ahead for the sampler
    eng.lead_xy_odom, eng.lead_distance = np.array([pose[0] + LEAD_AHEAD_M, pose[1]]), LEAD_AHEAD_M


@pytest.fixture(scope="module")
def net():
    return make_net()


@pytest.fixture(scope="module")
def exported(net, tmp_path_factory):
    out = tmp_path_factory.mktemp("onnx")
    return out, export_onnx(net, out, frames=list(frames(12)), lead_ahead_m=LEAD_AHEAD_M)


def test_dense_pooling_equals_masked_voxel_pool(net):
    g = torch.Generator().manual_seed(1)
    hf, wf = net.feature_size
    c, d = net.cfg.feature_channels, net.cfg.depth_bins
    feats = torch.randn(3, c, hf, wf, generator=g)
    depth = torch.randn(3, d, hf, wf, generator=g).softmax(1)
    keep = (torch.rand(3, hf, wf, generator=g) < 0.3) & net.cell_valid[None]
    keep[2] = False  # an image without the lead
    masked = feats * keep[:, None]
    ref = masked_voxel_pool(masked, depth, keep, net.frustum_index, net.grid)
    got = dense_voxel_pool(masked, depth, net.frustum_index, net.grid)
    assert got.shape == ref.shape == (3, c, net.grid.nx, net.grid.ny)
    assert ref[:2].abs().sum(1).gt(0).sum() > 50 and ref[2].abs().max() == 0
    torch.testing.assert_close(got, ref, atol=1e-5, rtol=1e-5)


def test_both_graphs_match_pytorch(exported):
    out, report = exported
    assert (out / "frame_encoder.onnx").stat().st_size > 0 and (out / "fusion_planner.onnx").stat().st_size > 0
    assert json.loads((out / "export.json").read_text())["parity"] == report["parity"]
    rows = {(r["part"], r["output"]): r for r in report["parity"]}
    assert set(rows) == {("frame_encoder", "bev"), ("frame_encoder", "mask_logits"), ("frame_encoder", "cell_features"),
                         ("frame_encoder", "depth_prob"), ("fusion_planner", "poses"), ("fusion_planner", "speed"),
                         ("fusion_planner", "waypoints")}
    for r in rows.values():
        assert r["max_abs_diff"] <= PARITY_ATOL, r
    assert rows[("frame_encoder", "bev")]["max_abs_ref"] > 1e-3  # a non-trivial BEV was compared
    assert report["checked_on"]["kept_cells_first_frame"] > 20
    assert report["keep_mismatch_cells"] == 0 and report["ok"]
    assert report["n_history"] == 3 and report["opset"] >= 16


def test_engine_on_onnxruntime_plans_like_pytorch(net, exported):
    out, _ = exported
    ort_backend = OrtBackend(out, threads=1)
    assert ort_backend.cfg == net.cfg
    eng_t, eng_o = StreamingEngine(net), StreamingEngine(ort_backend)
    n_hist_frames = set()
    for img, t, pose in frames(10, seed=5):
        a, b = eng_t.step(img, t, pose), eng_o.step(img, t, pose)
        for eng in (eng_t, eng_o):
            stand_in_lead(eng, pose)
        assert a.waypoints is not None and b.waypoints is not None
        assert a.history_ids == b.history_ids and a.mask_cells == b.mask_cells > 0
        np.testing.assert_allclose(b.waypoints, a.waypoints, atol=1e-4)
        np.testing.assert_allclose(b.lead_pose, a.lead_pose, atol=1e-4)
        assert abs(b.lead_speed_mps - a.lead_speed_mps) < 1e-4
        assert a.mask_logits.shape == b.mask_logits.shape == a.keep.shape  # the supervisor's finer range
        np.testing.assert_allclose(b.mask_logits, a.mask_logits, atol=1e-4)
        n_hist_frames.add(len(set(a.history_ids)))
    assert max(n_hist_frames) > 1  # real histories were fused, not only the current frame
    assert eng_o.cache_bytes == eng_t.cache_bytes
    # faults are the engine's, whatever the backend
    black = eng_o.step(np.zeros((96, 128, 3), np.uint8), 10.0, (0.0, 0.0, 0.0))
    assert black.waypoints is None and "image black" in black.faults


def test_onnxruntime_pools_the_bev_again_when_only_the_largest_blob_is_lifted(net, exported):
    """With the engine's ``lift_largest_blob`` the ONNX backend pools the BEV of the filtered mask from the
    graph's cell features and depth: the same BEV as PyTorch's encode_frame with the same filter."""
    out, _ = exported
    ort_backend = OrtBackend(out, threads=1)
    dropped = 0
    for img, _, _ in frames(6, seed=5):
        x = torch.from_numpy(img).permute(2, 0, 1).float()[None] / 255
        with torch.no_grad():
            ref = net.encode_frame(x, keep_filter=keep_largest_blob)
            whole = net.encode_frame(x)
        got = ort_backend.encode(x, keep_largest_blob)
        torch.testing.assert_close(got["keep"], ref["keep"])
        left_out = int(whole["keep"].sum() - ref["keep"].sum())
        assert int(got["dropped_cells"][0]) == int(ref["dropped_cells"][0]) == left_out
        torch.testing.assert_close(got["bev"], ref["bev"], atol=PARITY_ATOL, rtol=0)
        dropped += left_out
    assert dropped > 0  # the mask held more than one blob: the BEV was pooled again


@pytest.mark.parametrize("lift_blob", ["all", "largest", "tracked"])
def test_the_engine_lifts_one_blob_alone_when_asked(net, exported, lift_blob):
    out, _ = exported
    eng = StreamingEngine(OrtBackend(out, threads=1), lift_blob=lift_blob)
    one_blob = lift_blob != "all"
    for img, t, pose in frames(3, seed=5):
        o = eng.step(img, t, pose)
        assert o.mask_cells == o.keep.sum() > 0
        assert (largest_blob(o.keep) == o.keep).all() == one_blob
        assert (o.dropped_cells > 0) == one_blob
    if lift_blob == "tracked":  # a new episode starts a new track
        assert eng.keep_filter.last is not None
        eng.reset()
        assert eng.keep_filter.last is None


def test_perception_only_single_frame_network_exports(tmp_path):
    net = make_net(perception_only=True, sampler="single")
    report = export_onnx(net, tmp_path, frames=list(frames(4)))
    assert report["ok"] and report["n_history"] == 0
    assert report["inputs"]["fusion_planner"] == ["bev_current", "bev_velocity", "velocity_rel"]
    assert report["outputs"]["fusion_planner"] == ["poses", "speed"]
    eng = StreamingEngine(OrtBackend(tmp_path, threads=1))
    ref = StreamingEngine(net)
    for img, t, pose in frames(4):
        a, b = ref.step(img, t, pose), eng.step(img, t, pose)
        assert a.waypoints is None and b.waypoints is None and b.history_ids == ()
        np.testing.assert_allclose(b.lead_pose, a.lead_pose, atol=1e-4)


def test_a_velocity_head_on_more_frames_exports(tmp_path):
    net = make_net(velocity_extra_s=[0.2, 0.8])
    report = export_onnx(net, tmp_path, frames=list(frames(20)), lead_ahead_m=LEAD_AHEAD_M)
    assert report["ok"], report["parity"]
    assert report["inputs"]["fusion_planner"] == ["bev_current", "bev_history", "history_rel", "bev_velocity",
                                                  "velocity_rel", "bev_velocity_extra", "velocity_extra_rel"]
    eng, ref = StreamingEngine(OrtBackend(tmp_path, threads=1)), StreamingEngine(net)
    for img, t, pose in frames(20):
        a, b = ref.step(img, t, pose), eng.step(img, t, pose)
        stand_in_lead(ref, pose)
        stand_in_lead(eng, pose)
        assert b.lead_speed_mps == pytest.approx(a.lead_speed_mps, abs=1e-4)
        np.testing.assert_allclose(b.waypoints, a.waypoints, atol=1e-4)


def test_cli_errors(tmp_path, capsys):
    assert main(["export", "--checkpoint", str(tmp_path / "nope.pt"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "nope.pt: checkpoint not found" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()
    assert main(["demo", "--agent", "expert", "--backend", "onnxruntime", "--out", str(tmp_path / "d")]) == 2
    assert "the expert has no network" in capsys.readouterr().err
    assert main(["evaluate", "--agent", "expert", "--backend", "onnxruntime", "--out", str(tmp_path / "e")]) == 2
    assert "agent 'expert' has none" in capsys.readouterr().err
    assert main(["evaluate", "--agent", "e2e", "--backend", "onnxruntime", "--checkpoint", str(tmp_path / "nope.pt"),
                 "--out", str(tmp_path / "e")]) == 2
    assert "checkpoint not found" in capsys.readouterr().err


def test_cli_export_of_a_checkpoint_and_the_agent_on_it(net, tmp_path):
    """The real path: a checkpoint, inputs recorded on simulator frames, the table; then the agent.

    In a subprocess: after numba's OpenMP threading layer has run the renderer in a process, every
    later PyTorch call there spends many times the CPU (measured 40-100x on this 2-core machine
    under load), which would slow the rest of this test module; the workqueue layer does not."""
    from fisheye_follow.agents.e2e import load_e2e_agent
    from fisheye_follow.errors import FisheyeFollowError
    from fisheye_follow.model.config import Config

    ckpt = save_checkpoint(tmp_path / "c.pt", net, None, None, 0, Config(model=net.cfg))
    out = tmp_path / "onnx"
    proc = subprocess.run([sys.executable, "-m", "fisheye_follow.cli", "export", "--checkpoint", str(ckpt), "--out",
                           str(out), "--frames", "2", "--scenario", "u_turn"], capture_output=True, text=True,
                          timeout=280, env={**os.environ, "NUMBA_THREADING_LAYER": "workqueue"})
    assert proc.returncode == 0, proc.stderr
    assert "| frame_encoder | bev |" in proc.stdout and "| fusion_planner | waypoints |" in proc.stdout
    info = json.loads((out / "export.json").read_text())
    assert info["ok"] and info["checked_on"]["frames"] == 2 and len(info["checkpoint_sha256"]) == 64
    agent = load_e2e_agent(ckpt, backend="onnxruntime", onnx_dir=out)  # reuses the export
    assert agent.engine.backend.name == "onnxruntime" and agent.engine.net is None
    with pytest.raises(FisheyeFollowError, match="unknown backend"):
        load_e2e_agent(ckpt, backend="tensorrt")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "export.json").write_text(json.dumps({**info, "checkpoint_sha256": "0" * 64}))
    with pytest.raises(FisheyeFollowError, match="another checkpoint"):
        load_e2e_agent(ckpt, backend="onnxruntime", onnx_dir=tmp_path / "other")


def test_the_frame_encoder_is_exact_on_several_threads(net, exported):
    """onnxruntime's ScatterND(add) races between intra-op threads (it lost points of a BEV cell: 0.2
    off a BEV of 1.7 in one frame of 12). The graph has no scatter, and on two threads every repeat
    of every frame matches PyTorch."""
    import onnx

    out, _ = exported
    ops = {n.op_type for n in onnx.load(str(out / "frame_encoder.onnx")).graph.node}
    assert not {"ScatterND", "ScatterElements", "Scatter"} & ops and "CumSum" in ops
    enc = OrtBackend(out, threads=2)
    for img, _, _ in frames(12, seed=5):
        x = torch.from_numpy(img).permute(2, 0, 1).float()[None] / 255
        ref = net.encode_frame(x)["bev"]
        for _ in range(3):
            got = enc.encode(x)["bev"]
            torch.testing.assert_close(got, ref, atol=PARITY_ATOL, rtol=0)


def test_an_export_of_an_older_format_is_redone_in_place(net, tmp_path):
    from fisheye_follow.model.config import Config
    from fisheye_follow.runtime.export import FORMAT, ensure_onnx

    ckpt = save_checkpoint(tmp_path / "c.pt", net, None, None, 0, Config(model=net.cfg))
    out = tmp_path / "onnx"
    export_onnx(ckpt, out, frames=list(frames(2)), lead_ahead_m=LEAD_AHEAD_M)
    meta = out / "export.json"
    meta.write_text(json.dumps({**json.loads(meta.read_text()), "format": "fisheye-follow-onnx-1"}))
    with pytest.raises(Exception, match="format 'fisheye-follow-onnx-1', this version reads"):
        OrtBackend(out)
    assert ensure_onnx(ckpt, out, frames=list(frames(2)), lead_ahead_m=LEAD_AHEAD_M) == out
    assert json.loads(meta.read_text())["format"] == FORMAT
    OrtBackend(out, threads=1)


def test_ensure_onnx_waits_for_another_exporter_and_then_finds_its_export(net, exported, tmp_path, monkeypatch):
    """Processes splitting an evaluation call ensure_onnx on one directory at once: the second waits
    on the first's lock and then reuses its export instead of writing the same files beside it."""
    import fcntl
    import threading

    import fisheye_follow.runtime.export as ex

    from fisheye_follow.model.config import Config

    out, _ = exported  # a current export (of the net itself: no checkpoint hash to compare)
    ckpt = save_checkpoint(tmp_path / "c.pt", net, None, None, 0, Config(model=net.cfg))
    calls = []
    monkeypatch.setattr(ex, "export_onnx", lambda *a, **k: calls.append(a))
    done = threading.Event()
    with open(out / ex.LOCK_FILE, "a") as held:  # another exporter holds the lock
        fcntl.flock(held, fcntl.LOCK_EX)
        t = threading.Thread(target=lambda: (ex.ensure_onnx(ckpt, out), done.set()))
        t.start()
        assert not done.wait(0.5)  # blocked while the lock is held
    t.join(10)
    assert done.is_set() and calls == []  # the export there was current: nothing exported again


def test_onnxruntime_backend_takes_pytorchs_thread_count_by_default(exported):
    """`--threads 1` sets PyTorch's count; an onnxruntime session left at its default would take every
    core in each of several processes sharing them."""
    out, _ = exported
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        assert OrtBackend(out).encoder.get_session_options().intra_op_num_threads == 1
        assert OrtBackend(out, threads=2).planner.get_session_options().intra_op_num_threads == 2
    finally:
        torch.set_num_threads(before)
