"""ClipDataset: clip shapes and contents, windows inside episodes, splits, DataLoader workers."""

import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from fisheye_follow.data import VECTOR_FIELDS, write_episode
from fisheye_follow.data.clips import SKY_DEPTH_M, ClipDataset, clip_collate, clip_worker_init, loader_throughput
from fisheye_follow.data.schema import synthetic_record

H, W = 48, 64
EPISODES = {0: ("train", 10), 1: ("test", 7), 2: ("train", 6), 3: ("train", 3)}  # id -> (split, frames)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    root = tmp_path_factory.mktemp("clips")
    records = {}
    for eid, (split, n) in EPISODES.items():
        records[eid] = synthetic_record(episode_id=eid, n=n, height=H, width=W, seed=eid, split=split)
        write_episode(root, records[eid])
    return root, records


def test_windows_stay_inside_episodes_and_splits(root):
    root, _ = root
    train = ClipDataset(root, "train", clip_len=4, stride=2)
    # episode 0: starts 0, 2, 4, 6; episode 2: 0, 2; episode 3 (3 frames) is too short
    assert [tuple(x) for x in train.index] == [(0, 0), (0, 2), (0, 4), (0, 6), (1, 0), (1, 2)]
    assert [e["episode_id"] for e in train.episodes] == [0, 2, 3]
    test = ClipDataset(root, "test", clip_len=4, stride=2)
    assert [e["episode_id"] for e in test.episodes] == [1] and len(test) == 2
    assert {e["episode_id"] for e in train.episodes}.isdisjoint(e["episode_id"] for e in test.episodes)
    for k in range(len(train)):
        item = train[k]
        eid, s = int(item["episode_id"]), int(item["start_index"])
        n = EPISODES[eid][1]
        assert s + 4 <= n
        t = item["t_s"].numpy()
        assert np.allclose(np.diff(t), 0.1, atol=1e-6) and np.isclose(t[0], 0.1 * s)
    assert len(ClipDataset(root, None, clip_len=4, stride=2)) == 8


def test_item_shapes_and_contents(root):
    root, records = root
    ds = ClipDataset(root, "train", clip_len=4, stride=2, depth_stride=4)
    item = ds[1]  # episode 0, frames 2..5
    rec = records[0]
    sl = slice(2, 6)
    assert item["image"].shape == (4, 3, H, W) and item["image"].dtype == torch.float32
    assert 0.0 <= item["image"].min() and item["image"].max() <= 1.0
    ref = torch.from_numpy(rec.rgb[sl]).permute(0, 3, 1, 2).float() / 255
    assert (item["image"] - ref).abs().mean() < 0.03  # JPEG
    for key in ("depth_m", "lead_mask", "valid_mask"):
        assert item[key].shape == (4, H // 4, W // 4) and item[key].dtype == torch.float32
    # reference pooling straight from the record
    d = rec.depth_m[sl].reshape(4, H // 4, 4, W // 4, 4)
    inside = d > 0
    ref_valid = inside.any(axis=(2, 4))
    ref_min = np.where(inside, d, np.inf).min(axis=(2, 4))
    ref_min = np.where(ref_valid, np.where(np.isinf(ref_min), SKY_DEPTH_M, ref_min), 0)
    assert np.array_equal(item["valid_mask"].numpy(), ref_valid.astype(np.float32))
    assert np.abs(item["depth_m"].numpy() - ref_min).max() <= 0.0051
    assert (item["depth_m"].numpy() == SKY_DEPTH_M).any() and np.isfinite(item["depth_m"].numpy()).all()
    frac = (rec.instance_id[sl] == 1).reshape(4, H // 4, 4, W // 4, 4).mean(axis=(2, 4))
    assert np.allclose(item["lead_mask"].numpy(), frac)
    assert np.isclose(item["lead_mask"].sum().item() * 16, rec.lead_visible_px[sl].sum())
    for spec in VECTOR_FIELDS:
        v = item[spec.name]
        assert v.dtype == torch.float32 and v.shape == (4, *np.shape(getattr(rec, spec.name))[1:]), spec.name
        assert np.allclose(v.numpy(), np.asarray(getattr(rec, spec.name), np.float64)[sl], atol=1e-5), spec.name
    assert item["waypoints_ego"].shape == (4, 10, 2)
    assert int(item["episode_id"]) == 0 and int(item["start_index"]) == 2 and np.isclose(float(item["dt_s"]), 0.1)


def test_resize_nearest_pooling_and_optional_targets(root):
    root, records = root
    ds = ClipDataset(root, "train", clip_len=2, stride=4, image_size=(32, 24), depth_stride=4,
                     depth_pool="nearest", with_mask=False)
    item = ds[0]
    assert item["image"].shape == (2, 3, 24, 32) and "lead_mask" not in item
    assert item["depth_m"].shape == (2, 6, 8)  # grid of the 32x24 image, 8x8 stored pixels per cell
    centre = records[0].depth_m[0][4::8, 4::8]
    expect = np.where(centre > 0, np.where(np.isinf(centre), SKY_DEPTH_M, centre), 0)
    assert np.abs(item["depth_m"][0].numpy() - expect).max() <= 0.0051
    no_depth = ClipDataset(root, "test", clip_len=2, with_depth=False)
    assert "depth_m" not in no_depth[0] and "valid_mask" in no_depth[0]
    with pytest.raises(ValueError, match="not an integer multiple"):
        ClipDataset(root, "train", clip_len=2, image_size=(40, 24), depth_stride=4)


def test_dataloader_with_two_workers(root):
    root, _ = root
    ds = ClipDataset(root, "train", clip_len=4, stride=2)
    # spawn: forking a process that already runs OpenMP / numba threads can deadlock the children
    loader = DataLoader(ds, batch_size=3, num_workers=2, collate_fn=clip_collate, worker_init_fn=clip_worker_init,
                        multiprocessing_context="spawn")
    batches = list(loader)
    assert [b["image"].shape[0] for b in batches] == [3, 3]
    b = batches[0]
    assert b["image"].shape == (3, 4, 3, H, W) and b["waypoints_ego"].shape == (3, 4, 10, 2)
    assert b["depth_m"].shape == (3, 4, H // 4, W // 4) and b["episode_id"].shape == (3,)
    got = sorted((int(e), int(s)) for bb in batches for e, s in zip(bb["episode_id"], bb["start_index"]))
    assert got == [(0, 0), (0, 2), (0, 4), (0, 6), (2, 0), (2, 2)]
    assert ds._readers == {}  # the parent process opened no episode for reading frames
    fps = loader_throughput(root, "train", batch_size=2, num_workers=0, max_batches=2, clip_len=4, stride=2)
    assert fps > 0
