"""The network: shapes, gradients, and the semantic mask really keeping non-lead features out."""

from dataclasses import replace

import pytest
import torch

from fisheye_follow.camera import default_rig
from fisheye_follow.model.network import FollowNet


@pytest.fixture
def make(tiny_config):
    def build(use_mask=True, perception_only=False):
        torch.manual_seed(0)
        m = replace(tiny_config().model, use_mask=use_mask, perception_only=perception_only)
        return FollowNet(m, default_rig()).eval(), m

    return build


def run_all(net, images, gt_mask=None):
    b = images.shape[0]
    idx = torch.arange(b)
    hist = torch.stack([idx, idx, idx], 1)
    rel = torch.zeros(b, 3, 3)
    return net(images, gt_mask, idx, hist, rel, idx, torch.zeros(b, 3))


def test_shapes_and_gradients(make):
    net, m = make()
    net.train()
    images = torch.rand(4, 3, 96, 128)
    hf, wf = net.feature_size
    gt = torch.zeros(4, hf, wf)
    gt[:, 8:14, 12:20] = 1
    out, enc = run_all(net, images, gt)
    assert out["waypoints"].shape == (4, 10, 2) and out["poses"].shape == (4, 4, 3) and out["speed"].shape == (4,)
    assert enc["bev"].shape == (4, m.bev_channels, net.grid.nx, net.grid.ny)
    assert enc["depth_logits"].shape == (4, m.depth_bins, hf, wf) and enc["mask_logits"].shape == (4, hf, wf)
    loss = out["waypoints"].sum() + out["poses"].sum() + out["speed"].sum() + enc["depth_logits"].mean() + \
        enc["mask_logits"].mean()
    loss.backward()
    for name, p in net.named_parameters():
        assert p.grad is not None and torch.isfinite(p.grad).all(), name
    # the planning loss alone reaches the backbone (through the lifted lead cells) ...
    net.zero_grad()
    out, enc = run_all(net, images, gt)
    out["waypoints"].sum().backward()
    assert net.backbone.fuse[0][0].weight.grad.abs().sum() > 0
    # ... but never the mask head: the binarised mask carries no gradient
    assert all(p.grad is None or p.grad.abs().sum() == 0 for p in net.mask_head.parameters())


def test_mask_removes_non_lead_features_from_the_bev(make):
    """Change every feature outside the lead mask: the BEV and everything after it stay the same."""
    net, _ = make()
    images = torch.rand(2, 3, 96, 128)
    hf, wf = net.feature_size
    lead = torch.zeros(2, hf, wf, dtype=torch.bool)
    lead[:, 9:13, 14:19] = True
    real_forward = net.backbone.forward

    def perturbed(x, scale):
        f = real_forward(x)
        noise = torch.randn_like(f) * scale
        return torch.where(lead[:, None], f, f + noise)  # background features only

    outs = []
    for scale in (0.0, 5.0):
        net.backbone.forward = lambda x, s=scale: perturbed(x, s)
        with torch.no_grad():
            out, enc = run_all(net, images, lead.float())
        outs.append((out, enc))
    net.backbone.forward = real_forward
    (o1, e1), (o2, e2) = outs
    torch.testing.assert_close(e1["bev"], e2["bev"])
    torch.testing.assert_close(o1["fused"], o2["fused"])
    torch.testing.assert_close(o1["waypoints"], o2["waypoints"])
    # the unmasked ablation is sensitive to the same change
    net_nm, _ = make(use_mask=False)
    real = net_nm.backbone.forward
    res = []
    for scale in (0.0, 5.0):
        net_nm.backbone.forward = lambda x, s=scale: torch.where(lead[:, None], real(x), real(x) + s)
        with torch.no_grad():
            res.append(run_all(net_nm, images)[1]["bev"])
    assert (res[0] - res[1]).abs().max() > 1e-3


def test_a_keep_filter_lifts_only_the_cells_it_keeps(make):
    """The engine's ``lift_largest_blob`` hands encode_frame a filter of the binarised mask: the BEV is
    then the one of the filtered mask, and the dropped cells' features do not reach it."""
    net, m = make()
    net.cfg = replace(m, mask_threshold=0.0)  # every lens cell kept: the filter has cells to drop
    images = torch.rand(2, 3, 96, 128)
    hf, wf = net.feature_size

    def left_half(keep):
        out = keep.clone()
        out[..., wf // 2:] = False
        return out

    with torch.no_grad():
        whole = net.encode_frame(images)
        got = net.encode_frame(images, keep_filter=left_half)
        ref = net.encode_frame(images, gt_mask=left_half(whole["keep"]).float())
    assert got["keep"].sum() < whole["keep"].sum() and got["keep"].sum() > 0
    torch.testing.assert_close(got["keep"], left_half(whole["keep"]))
    torch.testing.assert_close(got["bev"], ref["bev"])
    assert (got["bev"] - whole["bev"]).abs().max() > 1e-3
    torch.testing.assert_close(got["mask_logits"], whole["mask_logits"])


def test_empty_mask_gives_an_empty_bev_and_perception_only_has_no_planner(make):
    net, _ = make()
    hf, wf = net.feature_size
    with torch.no_grad():
        out, enc = run_all(net, torch.rand(2, 3, 96, 128), torch.zeros(2, hf, wf))
    assert enc["bev"].abs().sum() == 0 and torch.isfinite(out["waypoints"]).all()
    net_p, _ = make(perception_only=True)
    with torch.no_grad():
        out, _ = run_all(net_p, torch.rand(2, 3, 96, 128))
    assert "waypoints" not in out and out["poses"].shape == (2, 4, 3)


def test_per_image_choice_of_ground_truth_or_predicted_mask(make):
    net, _ = make()
    hf, wf = net.feature_size
    gt = torch.zeros(2, hf, wf)
    gt[:, 8:12, 10:16] = 1
    with torch.no_grad():
        enc = net.encode_frame(torch.rand(2, 3, 96, 128), gt, torch.tensor([True, False]))
    predicted = (torch.sigmoid(enc["mask_logits"][1]) >= net.cfg.mask_threshold) & net.cell_valid
    assert torch.equal(enc["keep"][0], (gt[0] >= 0.5) & net.cell_valid)
    assert torch.equal(enc["keep"][1], predicted)


def test_teacher_forcing_fades_out(tiny_config):
    from fisheye_follow.model.train import gt_mask_probability

    cfg = tiny_config(gt_mask_steps=100)
    assert [gt_mask_probability(s, cfg) for s in (0, 99, 100, 150, 200, 500)] == [1.0, 1.0, 1.0, 0.5, 0.0, 0.0]
    cfg = tiny_config(gt_mask_steps=100, gt_mask_fade_steps=0)
    assert [gt_mask_probability(s, cfg) for s in (0, 99, 100, 101)] == [1.0, 1.0, 0.0, 0.0]
    cfg = tiny_config(gt_mask_steps=100, gt_mask_fade_steps=50)
    assert [gt_mask_probability(s, cfg) for s in (99, 125, 150)] == [1.0, 0.5, 0.0]


def test_ego_motion_input_starts_neutral_and_then_steers_the_plan(tiny_config):
    torch.manual_seed(0)
    base_cfg = tiny_config().model
    base = FollowNet(base_cfg, default_rig()).eval()
    net = FollowNet(replace(base_cfg, planner_ego_motion=True), default_rig()).eval()
    missing, unexpected = net.load_state_dict(base.state_dict(), strict=False)
    assert not unexpected and missing and all(k.startswith("ego_motion_in.") for k in missing)
    images = torch.rand(2, 3, 96, 128)
    motion = torch.tensor([[3.0, 0.0], [8.0, 0.2]])
    with torch.no_grad():
        enc = net.encode_frame(images)
        args = (enc["bev"], [enc["bev"]], [torch.zeros(2, 3)], enc["bev"], torch.zeros(2, 3))
        ref = base.fuse_and_plan(*args)["waypoints"]
        same = net.fuse_and_plan(*args, ego_motion=motion)["waypoints"]
        assert torch.allclose(ref, same)  # zero-initialised: the pre-trained planner is unchanged
        torch.nn.init.normal_(net.ego_motion_in[-1].weight)
        moved = net.fuse_and_plan(*args, ego_motion=motion)["waypoints"]
        assert (moved - ref).abs().max() > 1e-3
    with pytest.raises(ValueError, match="ego_motion"):
        net.fuse_and_plan(*args)


def test_a_velocity_head_on_more_frames_reads_each_of_them(tiny_config):
    torch.manual_seed(0)
    m = replace(tiny_config().model, velocity_extra_s=(0.2, 0.8))
    net = FollowNet(m, default_rig()).eval()
    b, shape = 2, (m.bev_channels, net.grid.nx, net.grid.ny)
    bevs = [torch.rand(b, *shape) for _ in range(7)]  # current, 3 history, velocity, 2 extra
    rels = [torch.tensor([[-1.0 * k, 0.1 * k, 0.05 * k]]).repeat(b, 1) for k in range(1, 7)]
    args = (bevs[0], bevs[1:4], rels[:3], bevs[4], rels[3], None)
    out = net.fuse_and_plan(*args, bevs[5:], rels[4:])
    assert out["speed"].shape == (b,)
    for i in range(2):  # each extra frame moves the speed, and nothing else
        moved = list(bevs[5:])
        moved[i] = torch.rand(b, *shape)
        other = net.fuse_and_plan(*args, moved, rels[4:])
        assert (other["speed"] - out["speed"]).abs().min() > 0
        torch.testing.assert_close(other["waypoints"], out["waypoints"])
    with pytest.raises(ValueError, match="reads 2 more past frames, got 1"):
        net.fuse_and_plan(*args, bevs[5:6], rels[4:5])
    net.train()  # the per-frame path gives the same numbers with the BatchNorm statistics fixed
    for mod in net.modules():
        if isinstance(mod, torch.nn.BatchNorm2d):
            mod.eval()
    torch.testing.assert_close(net.fuse_and_plan(*args, bevs[5:], rels[4:])["speed"], out["speed"], rtol=1e-5,
                               atol=1e-6)


def test_eval_mode_batches_the_frame_embeddings_with_the_same_result(make):
    """Eval mode warps and embeds all history frames in one batch; per-frame calls give the same numbers."""
    net, m = make()
    torch.manual_seed(1)
    for mod in net.modules():  # BatchNorm statistics that are not the identity
        if isinstance(mod, torch.nn.BatchNorm2d):
            mod.running_mean.uniform_(-0.5, 0.5)
            mod.running_var.uniform_(0.5, 2.0)
    b, shape = 2, (m.bev_channels, net.grid.nx, net.grid.ny)
    bevs = [torch.rand(b, *shape) for _ in range(5)]  # current, 3 history, velocity
    rels = [torch.tensor([[-1.0 * k, 0.1 * k, 0.05 * k]]).repeat(b, 1) for k in range(1, 5)]
    args = (bevs[0], bevs[1:4], rels[:3], bevs[4], rels[3])
    batched = net.fuse_and_plan(*args)
    net.train()
    for mod in net.modules():  # the per-frame (training) path with the same fixed normalisation
        if isinstance(mod, torch.nn.BatchNorm2d):
            mod.eval()
    per_frame = net.fuse_and_plan(*args)
    for k in ("poses", "speed", "waypoints"):
        torch.testing.assert_close(batched[k], per_frame[k], rtol=1e-5, atol=1e-6)
