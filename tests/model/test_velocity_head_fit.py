"""The velocity head refitted on more past frames: the rest of the network kept, the fit on the
frozen network's embeddings equal to what the network computes."""

import numpy as np
import pytest
import torch

from fisheye_follow.cli import main
from fisheye_follow.data.episode_store import EpisodeReader, list_episodes
from fisheye_follow.errors import FisheyeFollowError
from fisheye_follow.model.train import load_checkpoint, read_checkpoint
from fisheye_follow.model.velocity_head_fit import episode_embeddings, fit_velocity_head, past_frames
from fisheye_follow.sim.odometry import relative_pose

from conftest import tiny_checkpoint


def test_past_frames_are_clamped_at_the_first_one():
    np.testing.assert_array_equal(past_frames(6, 0.1, (0.5, 0.2)), [[0, 0], [0, 0], [0, 0], [0, 1], [0, 2], [0, 3]])
    assert past_frames(30, 0.05, (0.5,))[-1, 0] == 19


@pytest.fixture(scope="module")
def fitted(tiny_dataset, tmp_path_factory):
    d = tmp_path_factory.mktemp("fit")
    src = tiny_checkpoint(d / "net.pt")
    torch.manual_seed(0)
    report = fit_velocity_head(src, [tiny_dataset], [0.2, 0.8], d / "fit.pt", epochs=300, progress=False)
    return src, d / "fit.pt", report


def test_only_the_velocity_head_changes(fitted):
    src, out, report = fitted
    a, b = read_checkpoint(src)["model"], read_checkpoint(out)["model"]
    assert set(a) == set(b)
    for k in a:
        if not k.startswith("velocity_head."):
            assert torch.equal(a[k], b[k]), k
    assert b["velocity_head.0.weight"].shape[1] == 2 * a["velocity_head.0.weight"].shape[1]  # 4 frames, not 2
    net, ckpt = load_checkpoint(out)
    assert net.cfg.velocity_extra_s == (0.2, 0.8)
    assert ckpt["velocity_head_fit"] == report and report["episodes"]["test"] >= 1
    assert report["train_loss"]["last_epoch"] < 0.5 * report["train_loss"]["first_epoch"]
    assert report["test"]["new"]["all"]["frames"] == report["test"]["old"]["all"]["frames"] > 0


def test_the_embeddings_it_fits_on_are_the_networks_own(fitted, tiny_dataset):
    """The head applied to the extracted embeddings gives the speed the refitted network computes
    from the frames themselves (fuse_and_plan, as the engine calls it)."""
    _, out, _ = fitted
    net, _ = load_checkpoint(out)
    path = list_episodes(tiny_dataset)[0]
    emb = episode_embeddings(net, path, (0.5, 0.2, 0.8))
    with EpisodeReader(path) as r:
        v = r.vectors()
        rgb = r.frames(list(range(len(v["t_s"]))), images=("rgb",))["rgb"]
    x = torch.from_numpy(np.stack(rgb)).permute(0, 3, 1, 2).float() / 255.0
    t = 12
    with torch.no_grad():
        bev = net.encode_frame(x)["bev"]
        rel = lambda j: torch.tensor([relative_pose(tuple(v["odom_pose"][t]), tuple(v["odom_pose"][j]))],  # noqa: E731
                                     dtype=torch.float32)
        ref = net.fuse_and_plan(bev[t:t + 1], [bev[t - 1:t]] * 3, [rel(t - 1)] * 3, bev[t - 5:t - 4], rel(t - 5),
                                None, [bev[t - 2:t - 1], bev[t - 8:t - 7]], [rel(t - 2), rel(t - 8)])["speed"]
        got = net.velocity_head(torch.from_numpy(emb.embeddings[t].astype(np.float32)).reshape(1, -1))[0, 0]
    assert float(got) == pytest.approx(float(ref[0]), abs=2e-2)  # the embeddings are kept as float16


def test_cli_prints_the_table_and_refuses_a_second_fit(fitted, tiny_dataset, tmp_path, capsys):
    src, out, _ = fitted
    assert main(["fit-velocity-head", "--checkpoint", str(src), "--data", str(tiny_dataset), "--extra-s", "0.3",
                 "--out", str(tmp_path / "f.pt"), "--epochs", "2"]) == 0
    text = capsys.readouterr().out
    assert "| the network's own |" in text and "| + [0.3] s |" in text
    with pytest.raises(FisheyeFollowError, match="already reads"):
        fit_velocity_head(out, [tiny_dataset], [0.3], tmp_path / "g.pt", epochs=1, progress=False)
    assert main(["fit-velocity-head", "--checkpoint", str(src), "--data", str(tmp_path / "nope"), "--extra-s", "0.3",
                 "--out", str(tmp_path / "h.pt")]) == 2
    assert "nope: dataset directory not found" in capsys.readouterr().err and not (tmp_path / "h.pt").exists()
