"""The pose head refitted on the frozen network's GRU states: the rest of the network kept, the
states it fits on equal to what the network computes, the tracked blob filter fed frame by frame."""

import numpy as np
import pytest
import torch

from fisheye_follow.cli import main
from fisheye_follow.data.episode_store import EpisodeReader, list_episodes
from fisheye_follow.errors import FisheyeFollowError
from fisheye_follow.model.head_fit import encode_episode
from fisheye_follow.model.mask_blob import TrackedBlob
from fisheye_follow.model.pose_head_fit import episode_states, fit_pose_head, pose_loss
from fisheye_follow.model.train import load_checkpoint, read_checkpoint
from fisheye_follow.sim.odometry import relative_pose

from conftest import tiny_checkpoint


@pytest.fixture(scope="module")
def fitted(tiny_dataset, tmp_path_factory):
    d = tmp_path_factory.mktemp("pose_fit")
    src = tiny_checkpoint(d / "net.pt")
    report = fit_pose_head(src, [tiny_dataset], d / "fit.pt", epochs=200, lr=3e-3, progress=False)
    return src, d / "fit.pt", report


def _frames(path):
    with EpisodeReader(path) as r:
        v = r.vectors()
        rgb = r.frames(list(range(len(v["t_s"]))), images=("rgb",))["rgb"]
    return v, torch.from_numpy(np.stack(rgb)).permute(0, 3, 1, 2).float() / 255.0


def test_only_the_pose_head_changes_and_it_fits(fitted):
    src, out, report = fitted
    a, b = read_checkpoint(src)["model"], read_checkpoint(out)["model"]
    assert set(a) == set(b)
    changed = {k for k in a if not torch.equal(a[k], b[k])}
    assert changed and all(k.startswith("pose_head.") for k in changed)
    _, ckpt = load_checkpoint(out)
    assert ckpt["pose_head_fit"] == report and report["lift_blob"] == "all"  # the tiny file records no supervisor
    assert report["history"] == "engine"
    assert report["train_loss"]["last_epoch"] < 0.5 * report["train_loss"]["first_epoch"]
    old, new = report["train_fit"]["old"], report["train_fit"]["new"]
    assert new["frames"] == old["frames"] > 0 and new["position_mae_m"] < old["position_mae_m"]
    assert report["test"]["new"]["frames"] == report["test"]["old"]["frames"] > 0


def test_the_states_it_fits_on_are_the_networks_own(fitted, tiny_dataset):
    """The head on the extracted GRU states gives the poses fuse_and_plan computes from the same frames."""
    _, out, _ = fitted
    net, _ = load_checkpoint(out)
    path = list_episodes(tiny_dataset)[0]
    st = episode_states(net, path, "all", noise_m=0.2, seed=0, history="labels")
    v, x = _frames(path)
    assert st.states.shape == (len(x), 4, net.cfg.fusion_hidden) and st.history.shape == (len(x), 3)
    t = 14
    hist = [int(j) for j in st.history[t]]
    rel = lambda j: torch.tensor([relative_pose(tuple(v["odom_pose"][t]), tuple(v["odom_pose"][j]))],  # noqa: E731
                                 dtype=torch.float32)
    with torch.no_grad():
        bev = net.encode_frame(x)["bev"]
        ref = net.fuse_and_plan(bev[t:t + 1], [bev[j:j + 1] for j in hist], [rel(j) for j in hist], bev[t - 5:t - 4],
                                rel(t - 5), torch.zeros(1, 2))["poses"][0]
        got = net.pose_head(torch.from_numpy(st.states[t].astype(np.float32)))
    np.testing.assert_allclose(got.numpy(), ref.numpy(), atol=2e-2)  # the states are kept as float16
    lead = np.array([relative_pose(tuple(v["ego_pose_world"][t]), tuple(v["lead_pose_world"][j])) for j in hist + [t]])
    np.testing.assert_allclose(st.labels[t], lead, atol=1e-5)


def test_the_engine_history_gives_the_states_the_engine_reads(fitted, tiny_dataset):
    """history="engine": the frames the streaming engine picked on its own estimates, and the head on the
    states gives, frame by frame, the lead pose the engine read."""
    from fisheye_follow.runtime.engine import StreamingEngine

    _, out, _ = fitted
    net, _ = load_checkpoint(out)
    path = list_episodes(tiny_dataset)[0]
    st = episode_states(net, path, "tracked", noise_m=0.2, seed=0, history="engine")
    v, _ = _frames(path)
    with EpisodeReader(path) as r:
        rgb = r.frames(list(range(len(v["t_s"]))), images=("rgb",))["rgb"]
    engine = StreamingEngine(net, lift_blob="tracked")
    read, picked = [], []
    for k, image in enumerate(rgb):
        o = engine.step(image, float(v["t_s"][k]), tuple(v["odom_pose"][k]),
                        (float(v["odom_speed_mps"][k]), float(v["odom_yaw_rate_radps"][k])))
        read.append(o.lead_pose)
        picked.append(o.history_ids)
    np.testing.assert_array_equal(st.history, np.array(picked))
    assert len({tuple(h) for h in picked}) > 3  # the history moves along the episode
    with torch.no_grad():
        got = net.pose_head(torch.from_numpy(st.states[:, -1].astype(np.float32))).numpy()
    np.testing.assert_allclose(got, np.array(read), atol=2e-2)  # the states are kept as float16
    with pytest.raises(FisheyeFollowError, match="history must be one of engine, labels"):
        episode_states(net, path, "tracked", noise_m=0.2, seed=0, history="queue")


class _EveryOtherFrame:
    """A stateful keep filter of one stream, like TrackedBlob: lifts the odd frames only."""

    def __init__(self):
        self.calls = 0

    def __call__(self, keep):
        assert keep.shape[0] == 1, "a stream filter gets one frame at a time"
        self.calls += 1
        return keep if self.calls % 2 == 0 else torch.zeros_like(keep)


def test_a_stream_filter_is_fed_the_frames_one_by_one_in_order(tiny_dataset, tmp_path):
    """Batched encoding with a stateful filter equals encoding one frame at a time, as the engine does."""
    net, _ = load_checkpoint(tiny_checkpoint(tmp_path / "net.pt", mask_threshold=0.0))  # every lens cell kept
    path = list_episodes(tiny_dataset)[0]
    _, x = _frames(path)
    got = encode_episode(net, path, keep_filter=_EveryOtherFrame(), batch=7)
    one = _EveryOtherFrame()
    with torch.no_grad():
        ref = torch.cat([net.encode_frame(x[i:i + 1], keep_filter=one)["bev"] for i in range(len(x))])
    assert one.calls == len(x) and float(ref[1].abs().sum()) > 0 and float(ref[0].abs().sum()) == 0
    torch.testing.assert_close(got, ref)
    TrackedBlob()(torch.ones(1, 4, 4, dtype=torch.bool))  # the filter the fit uses takes the same (1, Hf, Wf)


def test_pose_loss_wraps_the_yaw():
    p = torch.tensor([[1.0, 2.0, np.pi - 0.05]])
    y = torch.tensor([[1.5, 2.0, -np.pi + 0.05]])
    assert float(pose_loss(p, y)) == pytest.approx(0.25 + 0.1, abs=1e-5)


def test_cli_prints_the_table_and_its_errors(fitted, tiny_dataset, tmp_path, capsys):
    src, _, _ = fitted
    assert main(["fit-pose-head", "--checkpoint", str(src), "--data", str(tiny_dataset),
                 "--out", str(tmp_path / "f.pt"), "--epochs", "2"]) == 0
    text = capsys.readouterr().out
    assert "| the network's own | test |" in text and "| refitted | train |" in text and (tmp_path / "f.pt").exists()
    assert main(["fit-pose-head", "--checkpoint", str(src), "--data", str(tmp_path / "nope"),
                 "--out", str(tmp_path / "h.pt")]) == 2
    assert "nope: dataset directory not found" in capsys.readouterr().err and not (tmp_path / "h.pt").exists()
    assert main(["fit-pose-head", "--checkpoint", str(src), "--data", str(tiny_dataset), "--lift-blob", "biggest",
                 "--out", str(tmp_path / "h.pt")]) == 2
    assert "--lift-blob must be one of all, largest, tracked" in capsys.readouterr().err
    assert main(["fit-pose-head", "--checkpoint", str(src), "--data", str(tiny_dataset), "--history", "truth",
                 "--out", str(tmp_path / "h.pt")]) == 2
    assert "history must be one of engine, labels, got 'truth'" in capsys.readouterr().err


def test_the_cache_is_read_back_and_keyed_by_the_network(fitted, tiny_dataset, tmp_path, monkeypatch):
    import fisheye_follow.model.pose_head_fit as phf

    src, _, report = fitted
    cache = tmp_path / "cache"
    first = fit_pose_head(src, [tiny_dataset], tmp_path / "a.pt", epochs=200, lr=3e-3, cache_dir=cache, progress=False)
    assert first["test"] == report["test"] and len(list(cache.glob("*.npz"))) == len(list_episodes(tiny_dataset))

    def no_encoding(*args, **kwargs):
        raise AssertionError("encoded again")

    monkeypatch.setattr(phf, "episode_states", no_encoding)
    again = fit_pose_head(src, [tiny_dataset], tmp_path / "b.pt", epochs=200, lr=3e-3, cache_dir=cache, progress=False)
    assert again["test"] == report["test"]
    with pytest.raises(AssertionError, match="encoded again"):  # another network: the cache does not fit it
        fit_pose_head(tmp_path / "a.pt", [tiny_dataset], tmp_path / "c.pt", epochs=1, cache_dir=cache, progress=False)
    with pytest.raises(AssertionError, match="encoded again"):  # nor states of another history
        fit_pose_head(src, [tiny_dataset], tmp_path / "c.pt", epochs=1, cache_dir=cache, progress=False,
                      history="labels")


def test_a_release_keeps_the_fit_report(fitted, tmp_path):
    from fisheye_follow.model.train import release_weights

    _, out, report = fitted
    rel = read_checkpoint(release_weights(out, tmp_path / "rel.pt"))
    assert rel["pose_head_fit"] == report
    assert torch.equal(rel["model"]["pose_head.2.weight"], read_checkpoint(out)["model"]["pose_head.2.weight"].half())


def test_a_training_checkpoints_optimiser_state_is_left_out(fitted, tiny_dataset, tmp_path):
    """Resuming a training from the refitted file would pair the old head's optimiser moments with the new head."""
    src, _, _ = fitted
    ckpt = read_checkpoint(src)
    ckpt.update({"optimizer": {"state": {}}, "scheduler": {"last_epoch": 3}, "torch_rng": torch.get_rng_state()})
    torch.save(ckpt, tmp_path / "training.pt")
    fit_pose_head(tmp_path / "training.pt", [tiny_dataset], tmp_path / "fit.pt", epochs=1, progress=False)
    out = read_checkpoint(tmp_path / "fit.pt")
    assert not {"optimizer", "scheduler", "torch_rng"} & set(out) and out["config"] == ckpt["config"]
