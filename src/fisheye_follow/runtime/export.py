"""ONNX export of the streaming network, and an onnxruntime backend for the streaming engine.

``fisheye-follow export --checkpoint C --out DIR`` writes two graphs, the two halves of
:class:`~fisheye_follow.runtime.engine.StreamingEngine`'s step:

* ``frame_encoder.onnx`` (:class:`FrameEncoder`): ``image (1, 3, H, W)`` float in [0, 1] ->
  ``bev (1, C', NX, NY)``, ``mask_logits (1, Hf, Wf)``, ``keep (1, Hf, Wf)`` uint8 (the binarised mask
  that was lifted), and what the lifting was made of: ``cell_features (1, C', Hf, Wf)`` (the masked
  features after the 1x1 reduction) and ``depth_prob (1, D, Hf, Wf)``. With a ``keep_filter`` (the
  engine's ``lift_blob``) that drops cells, :class:`OrtBackend` pools the BEV again from those
  two, on the filtered mask, with the training code's sparse pooling and the export's
  ``frustum_index.npy``. The training code's :func:`~fisheye_follow.model.geometry.masked_voxel_pool`
  gathers the kept cells with ``nonzero`` (a data-dependent shape); the graph uses
  :class:`DensePool` instead: every frustum point that falls in the grid (a fixed set, known from the
  camera) is weighted by its depth probability and its *masked* feature and summed into its BEV cell
  as a segment sum over the points sorted by cell (``CumSum`` and two ``Gather``; no scatter-add,
  whose onnxruntime kernel races between threads). Cells outside the mask carry zero features, so
  the sum is the same. The 1x1 channel reduction (linear, no bias) is applied
  before the pooling instead of after it (they commute): half the channels to scatter.
* ``fusion_planner.onnx`` (:class:`FusionPlanner`): ``bev_current (1, C', NX, NY)``,
  ``bev_history (1, N, C', NX, NY)`` oldest first, ``history_rel (1, N, 3)``, ``bev_velocity``,
  ``velocity_rel (1, 3)`` (and ``bev_velocity_extra (1, V, C', NX, NY)``, ``velocity_extra_rel (1, V, 3)``
  for a network whose velocity head reads V more frames, ``velocity_extra_s``) -> ``poses (1, N + 1,
  3)``, ``speed (1,)``, ``waypoints (1, K, 2)`` (no waypoints for a perception-only network; no history
  inputs when N = 0, the single-frame sampler).

Both graphs are checked against the PyTorch network (``encode_frame`` and ``fuse_and_plan``, fp32)
on the inputs the real streaming engine produced over a few simulator frames; the largest absolute
difference of each output goes into ``export.json`` with the model config and the opset.

The sparse per-frame BEV cache, the sampler, the fault checks and the odometry stay in the
engine, in Python: :class:`OrtBackend` only replaces the two network calls.
"""

from __future__ import annotations

import atexit
import copy
import fcntl
import hashlib
import json
import math
import shutil
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn

from ..errors import FisheyeFollowError
from ..model.config import ModelConfig, as_plain, config_from_dict
from ..model.geometry import BevGrid, masked_voxel_pool
from ..model.network import FollowNet

FORMAT = "fisheye-follow-onnx-3"  # 3: the encoder also gives the cells it lifted (2: the pooling is a segment
# sum; 1: a racy ScatterND)
META_FILE = "export.json"
LOCK_FILE = ".export.lock"  # ensure_onnx holds it (flock) while it checks and exports
ENCODER_FILE = "frame_encoder.onnx"
PLANNER_FILE = "fusion_planner.onnx"
FRUSTUM_FILE = "frustum_index.npy"  # (Hf * Wf, D) int64: the BEV cell of every (feature cell, depth bin)
ENCODER_OUTPUTS = ["bev", "mask_logits", "keep", "cell_features", "depth_prob"]
DEFAULT_OPSET = 17  # grid_sample needs 16; 17 is the lowest with LayerNormalization, kept for headroom
#: parity of an ONNX output with PyTorch: |onnx - torch| <= ATOL + RTOL * max|torch|
ATOL, RTOL = 1e-4, 1e-4


# ----------------------------------------------------------------------------------------------
# exportable pieces
# ----------------------------------------------------------------------------------------------
class DensePool(nn.Module):
    """Static-shape equivalent of :func:`~fisheye_follow.model.geometry.masked_voxel_pool`.

    The frustum points inside the grid are a fixed list (``frustum_index >= 0``), so they are
    gathered with constant indices, sorted by their BEV cell once, here; each contributes
    ``depth_prob * feature``, and the sum over a cell's run of points is a difference of two rows of
    the running sum (``CumSum``; float32: only kept cells add to it, so it stays small, and the
    difference of two partial sums loses ~1e-7 of it; float64 cost 8x the time here).
    Features must already be multiplied by the mask (as ``encode_frame`` does): the points of cells
    outside the mask add exact zeros.

    Not a scatter-add: onnxruntime's CPU ``ScatterND(reduction="add")`` updates rows from several
    threads without atomics, so points of the same BEV cell were lost at random with more than one
    intra-op thread (measured: 0.2 off a BEV of at most 1.7; microsoft/onnxruntime#18048).
    """

    def __init__(self, frustum_index: torch.Tensor, grid: BevGrid):
        super().__init__()
        self.cells, self.nx, self.ny = grid.nx * grid.ny, grid.nx, grid.ny
        self.depth = frustum_index.shape[1]
        flat = frustum_index.reshape(-1).cpu()
        pts = torch.nonzero(flat >= 0)[:, 0]  # flat (feature cell, depth bin) index, hw * D + d
        bev = flat[pts]
        order = torch.argsort(bev, stable=True)
        pts, bev = pts[order], bev[order]
        self.register_buffer("point", pts, persistent=False)
        self.register_buffer("point_cell", pts // self.depth, persistent=False)  # its feature cell hw
        cells = torch.arange(self.cells)
        # cell k sums the sorted points [lo[k], hi[k]): rows hi and lo of the running sum with a zero row first
        self.register_buffer("run_lo", torch.searchsorted(bev, cells, right=False), persistent=False)
        self.register_buffer("run_hi", torch.searchsorted(bev, cells, right=True), persistent=False)

    def forward(self, features: torch.Tensor, depth_prob: torch.Tensor) -> torch.Tensor:
        b, c, h, w = features.shape
        f = features.reshape(b, c, h * w).transpose(1, 2).index_select(1, self.point_cell)  # (B, M, C)
        p = depth_prob.reshape(b, self.depth, h * w).transpose(1, 2).reshape(b, -1).index_select(1, self.point)
        contrib = p.unsqueeze(-1) * f  # (B, M, C), sorted by BEV cell
        run = torch.cat([contrib.new_zeros(b, 1, c), contrib.cumsum(1)], 1)  # (B, M + 1, C)
        out = run.index_select(1, self.run_hi) - run.index_select(1, self.run_lo)
        return out.view(b, self.nx, self.ny, c).permute(0, 3, 1, 2)


def dense_voxel_pool(features, depth_prob, frustum_index, grid: BevGrid) -> torch.Tensor:
    """Functional form of :class:`DensePool` (same arguments as ``masked_voxel_pool`` minus ``keep``)."""
    return DensePool(frustum_index, grid).to(features.device)(features, depth_prob)


def _export_copy(net: FollowNet) -> FollowNet:
    """A float32 eval copy on the CPU with the plain Swish (the memory-efficient one is an autograd
    Function the exporter cannot trace); the caller's network is left as it is."""
    net = copy.deepcopy(net).float().eval().cpu()
    net.backbone.net.set_swish(memory_efficient=False)
    return net


class FrameEncoder(nn.Module):
    """The per-frame half: ``FollowNet.encode_frame`` (inference, predicted mask) with :class:`DensePool`."""

    def __init__(self, net: FollowNet):
        super().__init__()
        self.net = net
        self.pool = DensePool(net.frustum_index, net.grid)
        r = net.bev_reduce
        self.reduce_first = r.bias is None and r.kernel_size == (1, 1) and r.out_channels <= r.in_channels

    def forward(self, image: torch.Tensor):
        net = self.net
        feats = net.features(image)
        depth_logits = net.depth_head(feats)
        mask_logits = net.mask_head(feats)[:, 0]
        keep = net.mask_keep(mask_logits)
        masked = feats * keep[:, None].to(feats.dtype)
        depth_prob = depth_logits.softmax(1)
        cells = net.bev_reduce(masked)  # bias-free 1x1: it commutes with the per-point weights of the pooling
        if self.reduce_first:  # pool fewer channels
            bev = self.pool(cells, depth_prob)
        else:
            bev = net.bev_reduce(self.pool(masked, depth_prob))
        return bev, mask_logits, keep.to(torch.uint8), cells, depth_prob


class FusionPlanner(nn.Module):
    """The temporal half: ``FollowNet.fuse_and_plan`` for one sample with exactly ``n_history`` frames.

    ``forward(bev_current, bev_history (1, N, C, NX, NY), history_rel (1, N, 3), bev_velocity,
    velocity_rel[, bev_velocity_extra (1, V, C, NX, NY), velocity_extra_rel (1, V, 3)][, ego_motion])``;
    with ``n_history = 0`` the two history inputs are left out, and the two extra velocity inputs
    without ``velocity_extra_s``.
    """

    def __init__(self, net: FollowNet, n_history: int):
        super().__init__()
        if n_history < 0:
            raise FisheyeFollowError(f"n_history must be >= 0, got {n_history}")
        self.net = net
        self.n = n_history
        self.v = len(net.cfg.velocity_extra_s)

    def forward(self, *inputs):
        motion, extra, extra_rel = None, [], []
        if self.net.cfg.planner_ego_motion:
            *inputs, motion = inputs
        if self.v:
            *inputs, bev_extra, rel_extra = inputs
            extra = [bev_extra[:, i] for i in range(self.v)]
            extra_rel = [rel_extra[:, i] for i in range(self.v)]
        if self.n:
            bev_current, bev_history, history_rel, bev_velocity, velocity_rel = inputs
            hist = [bev_history[:, i] for i in range(self.n)]
            rels = [history_rel[:, i] for i in range(self.n)]
        else:
            bev_current, bev_velocity, velocity_rel = inputs
            hist, rels = [], []
        out = self.net.fuse_and_plan(bev_current, hist, rels, bev_velocity, velocity_rel, motion, extra, extra_rel)
        if "waypoints" in out:
            return out["poses"], out["speed"], out["waypoints"]
        return out["poses"], out["speed"]

    @property
    def input_names(self) -> list[str]:
        hist = ["bev_history", "history_rel"] if self.n else []
        motion = ["ego_motion"] if self.net.cfg.planner_ego_motion else []
        extra = ["bev_velocity_extra", "velocity_extra_rel"] if self.v else []
        return ["bev_current", *hist, "bev_velocity", "velocity_rel", *extra, *motion]

    @property
    def output_names(self) -> list[str]:
        return ["poses", "speed"] + ([] if self.net.cfg.perception_only else ["waypoints"])


def history_frames(cfg: ModelConfig) -> int:
    """History frames the engine feeds ``fuse_and_plan`` each step (the single-frame sampler: none)."""
    return 0 if cfg.sampler == "single" else cfg.n_history


# ----------------------------------------------------------------------------------------------
# recording the engine's inputs
# ----------------------------------------------------------------------------------------------
class RecordingBackend:
    """Wraps an engine backend and keeps a copy of the inputs of every network call."""

    def __init__(self, inner):
        self.inner = inner
        self.cfg = inner.cfg
        self.device = inner.device
        self.encode_inputs: list[torch.Tensor] = []
        self.plan_inputs: list[tuple] = []

    def encode(self, image, keep_filter=None):
        self.encode_inputs.append(image.detach().cpu().clone())
        return self.inner.encode(image, keep_filter)

    def fuse_and_plan(self, bev_current, bev_history, history_rel, bev_velocity, velocity_rel, ego_motion=None,
                      bev_velocity_extra=(), velocity_extra_rel=()):
        cp = lambda t: None if t is None else t.detach().float().cpu().clone()  # noqa: E731
        self.plan_inputs.append((cp(bev_current), [cp(b) for b in bev_history], [cp(r) for r in history_rel],
                                 cp(bev_velocity), cp(velocity_rel), cp(ego_motion),
                                 [cp(b) for b in bev_velocity_extra], [cp(r) for r in velocity_extra_rel]))
        return self.inner.fuse_and_plan(bev_current, bev_history, history_rel, bev_velocity, velocity_rel,
                                        ego_motion, bev_velocity_extra, velocity_extra_rel)


def simulator_frames(image_size, n: int = 12, scenario: str = "route", seed: int = 0):
    """``n`` frames ``(image, t_s, odometry pose)`` of ``scenario`` driven by the expert."""
    from ..agents.expert import ExpertAgent
    from ..sim.scenario import build_world, get_scenario
    from ..sim.simulation import SimConfig, Simulation

    sim = Simulation(build_world(get_scenario(scenario), seed), config=SimConfig(image_size=tuple(image_size)))
    agent = ExpertAgent()
    agent.reset()
    obs = sim.reset()
    out = []
    for _ in range(n):
        out.append((obs.image, obs.t_s, obs.odometry.pose_odom))
        obs, _, done = sim.step(agent.step(obs))
        if done:
            break
    return out


def record_engine_inputs(net: FollowNet, frames, lead_ahead_m: float | None = None) -> RecordingBackend:
    """Run the real :class:`StreamingEngine` (PyTorch, fp32) over ``frames`` and keep its network inputs.

    ``lead_ahead_m``: stand in a lead this far ahead for the sampler (an untrained network's lead
    estimate is noise, which would keep every history on the current frame).
    """
    from .engine import StreamingEngine, TorchBackend

    rec = RecordingBackend(TorchBackend(net))
    eng = StreamingEngine(rec)
    for image, t, pose in frames:
        eng.step(image, t, pose)
        if lead_ahead_m is not None:
            eng.lead_xy_odom = np.array([pose[0] + lead_ahead_m * math.cos(pose[2]),
                                         pose[1] + lead_ahead_m * math.sin(pose[2])])
            eng.lead_distance = lead_ahead_m
    if not rec.encode_inputs:
        raise FisheyeFollowError("no frame reached the network (all faulty?): nothing to check the export on")
    return rec


# ----------------------------------------------------------------------------------------------
# export and check
# ----------------------------------------------------------------------------------------------
def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _ort_session(path, threads: int | None = None):
    import onnxruntime as ort

    so = ort.SessionOptions()
    if threads:
        so.intra_op_num_threads = threads
        so.inter_op_num_threads = 1
    so.log_severity_level = 3
    return ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])


def _require_onnx():
    try:
        import onnx  # noqa: F401
        import onnxruntime  # noqa: F401
    except ImportError as exc:
        raise FisheyeFollowError(f"ONNX export needs onnx and onnxruntime ({exc}); "
                                 "install them with: pip install -e '.[export]'") from None


def _plan_feed(n: int, inputs) -> dict:
    """``inputs``: ``(bev_current, history, history_rel, bev_velocity, velocity_rel, ego_motion, velocity
    extra frames, their poses)``, the lists as the engine passes them -> the fusion graph's feed."""
    cur, hist, rels, vel, vel_rel, motion, extra, extra_rel = inputs
    if len(hist) != n:
        raise FisheyeFollowError(f"the fusion graph was exported for {n} history frames, got {len(hist)}")
    feed = {"bev_current": cur, "bev_velocity": vel, "velocity_rel": vel_rel}
    if n:
        feed["bev_history"] = torch.stack(hist, 1)
        feed["history_rel"] = torch.stack(rels, 1)
    if len(extra):
        feed["bev_velocity_extra"] = torch.stack(list(extra), 1)
        feed["velocity_extra_rel"] = torch.stack(list(extra_rel), 1)
    if motion is not None:
        feed["ego_motion"] = motion
    return {k: np.ascontiguousarray(v.float().cpu().numpy()) for k, v in feed.items()}


def _torch_export(module, args, path, input_names, output_names, opset):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the legacy exporter's deprecation and tracer warnings
        torch.onnx.export(module, args, str(path), dynamo=False, opset_version=opset, input_names=input_names,
                          output_names=output_names, do_constant_folding=True)


def _diff_row(part, name, got, ref) -> dict:
    got, ref = np.asarray(got, np.float64), np.asarray(ref, np.float64)
    d = float(np.abs(got - ref).max()) if ref.size else 0.0
    scale = float(np.abs(ref).max()) if ref.size else 0.0
    return {"part": part, "output": name, "max_abs_diff": d, "max_abs_ref": scale,
            "ok": bool(math.isfinite(d) and d <= ATOL + RTOL * scale)}


def export_onnx(source, out_dir, frames=None, n_frames: int = 12, scenario: str = "route",
                opset: int = DEFAULT_OPSET, lead_ahead_m: float | None = 8.0, threads: int | None = None) -> dict:
    """Write ``frame_encoder.onnx``, ``fusion_planner.onnx`` and ``export.json`` to ``out_dir``.

    Args:
        source: a checkpoint path or a :class:`FollowNet`.
        frames: ``[(image uint8 (H, W, 3), t_s, odometry pose)]`` to record the check inputs on;
            default ``n_frames`` simulator frames of ``scenario`` (driven by the expert).
        lead_ahead_m: lead stand-in for the sampler while recording (None: the network's estimate).
    Returns:
        the report (also in ``export.json``): ``parity`` rows with the largest absolute difference
        of every output over the recorded inputs, ``ok`` when all are within ``ATOL + RTOL * max|ref|``.
    """
    _require_onnx()
    if opset < 16:
        raise FisheyeFollowError(f"opset {opset}: grid_sample (the BEV warp) needs opset 16 or later")
    ckpt_info = {}
    if isinstance(source, FollowNet):
        net = source
    else:
        from ..model.train import load_checkpoint

        path = Path(source)
        net, _ = load_checkpoint(path, "cpu")
        ckpt_info = {"checkpoint": str(path), "checkpoint_sha256": _sha256(path)}
    net = _export_copy(net)
    cfg = net.cfg
    n_hist = history_frames(cfg)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    t0 = time.perf_counter()
    if frames is None:
        frames = simulator_frames(cfg.image_size, n_frames, scenario)
    rec = record_engine_inputs(net, frames, lead_ahead_m)
    t_record = time.perf_counter() - t0

    enc = FrameEncoder(net).eval()
    planner = FusionPlanner(net, n_hist).eval()
    t0 = time.perf_counter()
    with torch.no_grad():
        _torch_export(enc, (rec.encode_inputs[0],), out / ENCODER_FILE, ["image"], ENCODER_OUTPUTS, opset)
        np.save(out / FRUSTUM_FILE, net.frustum_index.cpu().numpy().astype(np.int64))
        feed0 = _plan_feed(n_hist, rec.plan_inputs[0])
        _torch_export(planner, tuple(torch.from_numpy(feed0[k]) for k in planner.input_names), out / PLANNER_FILE,
                      planner.input_names, planner.output_names, opset)
    t_export = time.perf_counter() - t0

    # check: onnxruntime against the PyTorch network itself (encode_frame / fuse_and_plan), fp32
    s_enc, s_plan = _ort_session(out / ENCODER_FILE, threads), _ort_session(out / PLANNER_FILE, threads)
    worst: dict[tuple[str, str], dict] = {}
    keep_mismatch = 0

    def note(row):
        key = (row["part"], row["output"])
        if key not in worst or not (row["max_abs_diff"] <= worst[key]["max_abs_diff"]):
            worst[key] = row

    thr = cfg.mask_threshold
    thr_logit = math.log(thr / (1 - thr)) if 0 < thr < 1 else math.copysign(math.inf, thr - 0.5)
    keep_margin = 0.0  # the largest |logit - threshold logit| of a cell lifted by one side only
    with torch.no_grad():
        for x in rec.encode_inputs:
            ref = net.encode_frame(x)
            bev, logits, keep, cells, depth_prob = s_enc.run(None, {"image": x.numpy()})
            keep = torch.from_numpy(keep.astype(bool))
            differ = keep != ref["keep"]
            if differ.any():  # a logit at the threshold: compare the BEVs on the same (ONNX) mask
                keep_mismatch += int(differ.sum())
                keep_margin = max(keep_margin, float((ref["mask_logits"][differ] - thr_logit).abs().max()))
                ref = {**ref, "bev": net.encode_frame(x, gt_mask=keep.float())["bev"]}
            ref_cells = net.bev_reduce(net.features(x) * keep[:, None].float())
            note(_diff_row("frame_encoder", "bev", bev, ref["bev"]))
            note(_diff_row("frame_encoder", "mask_logits", logits, ref["mask_logits"]))
            note(_diff_row("frame_encoder", "cell_features", cells, ref_cells))
            note(_diff_row("frame_encoder", "depth_prob", depth_prob, ref["depth_logits"].softmax(1)))
        for inputs in rec.plan_inputs:
            ref = net.fuse_and_plan(*inputs)
            got = dict(zip(planner.output_names, s_plan.run(None, _plan_feed(n_hist, inputs))))
            for name in planner.output_names:
                note(_diff_row("fusion_planner", name, got[name], ref[name]))
    rows = sorted(worst.values(), key=lambda r: (r["part"] != "frame_encoder", r["output"]))
    lr = worst[("frame_encoder", "mask_logits")]
    logit_tol = max(lr["max_abs_diff"], ATOL + RTOL * lr["max_abs_ref"])
    kept = int(sum(int(net.encode_frame(x)["keep"].sum()) for x in rec.encode_inputs[:1]))
    import onnxruntime

    report = {
        "format": FORMAT, "opset": opset, "model": as_plain(cfg), "n_history": n_hist,
        "files": {"frame_encoder": ENCODER_FILE, "fusion_planner": PLANNER_FILE},
        "inputs": {"frame_encoder": ["image"], "fusion_planner": planner.input_names},
        "outputs": {"frame_encoder": ENCODER_OUTPUTS, "fusion_planner": planner.output_names},
        "checked_on": {"frames": len(rec.encode_inputs), "plan_calls": len(rec.plan_inputs),
                       "kept_cells_first_frame": kept},
        "parity": rows, "keep_mismatch_cells": keep_mismatch, "keep_mismatch_max_margin": keep_margin,
        "tolerance": {"atol": ATOL, "rtol": RTOL},
        # a cell may fall on either side of the threshold only when its logit is within the logits' tolerance of it
        "ok": all(r["ok"] for r in rows) and keep_margin <= logit_tol,
        "timing_s": {"record": round(t_record, 2), "export": round(t_export, 2)},
        "versions": {"torch": torch.__version__, "onnxruntime": onnxruntime.__version__},
        **ckpt_info,
    }
    (out / META_FILE).write_text(json.dumps(report, indent=2))
    return report


def parity_table(report: dict) -> str:
    lines = ["| part | output | max abs diff | max abs value | within tolerance |", "|---|---|---|---|---|"]
    for r in report["parity"]:
        lines.append(f"| {r['part']} | {r['output']} | {r['max_abs_diff']:.2e} | {r['max_abs_ref']:.3g} | "
                     f"{'yes' if r['ok'] else 'NO'} |")
    tol = report["tolerance"]
    c = report["checked_on"]
    lines += ["", f"checked on {c['frames']} frames / {c['plan_calls']} planning calls recorded from the streaming "
              f"engine; tolerance |diff| <= {tol['atol']:g} + {tol['rtol']:g} * max|value|; opset {report['opset']}",
              f"lifted-mask cells that differ: {report['keep_mismatch_cells']}"
              + (f" (logits within {report['keep_mismatch_max_margin']:.1e} of the threshold; the BEV is compared on "
                 "the ONNX mask there)" if report["keep_mismatch_cells"] else "")]
    return "\n".join(lines)


def ensure_onnx(checkpoint, onnx_dir=None, **kwargs) -> Path:
    """The export directory of ``checkpoint``: ``onnx_dir`` when it already holds this checkpoint's
    export in this version's format, else a fresh export into it (a new temporary directory when None)."""
    ckpt = Path(checkpoint)
    if not ckpt.exists():
        raise FisheyeFollowError(f"{ckpt}: checkpoint not found")
    if onnx_dir is None:
        onnx_dir = Path(tempfile.mkdtemp(prefix="fisheye_follow_onnx_"))
        atexit.register(shutil.rmtree, onnx_dir, True)  # the sessions keep the graphs in memory
    d = Path(onnx_dir)
    d.mkdir(parents=True, exist_ok=True)
    # one exporter at a time: processes splitting an evaluation over the same directory wait for the
    # first one's export and then find it done
    with open(d / LOCK_FILE, "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        meta = d / META_FILE
        if meta.exists():
            info = json.loads(meta.read_text())
            if info.get("checkpoint_sha256") not in (None, _sha256(ckpt)):
                raise FisheyeFollowError(f"{d} holds the export of another checkpoint ({info.get('checkpoint')}); "
                                         f"export {ckpt} into a new directory")
            if info.get("format") == FORMAT:
                return d  # else an older format of the same checkpoint: export it again, in place
        export_onnx(ckpt, d, **kwargs)
    return d


# ----------------------------------------------------------------------------------------------
# the engine backend
# ----------------------------------------------------------------------------------------------
class OrtBackend:
    """The streaming engine's two network calls on onnxruntime (CPU), from an export directory."""

    name = "onnxruntime"

    def __init__(self, onnx_dir, threads: int | None = None):
        """``threads``: onnxruntime's intra-op threads; default PyTorch's (what ``--threads`` sets), so
        several processes sharing the cores do not each take all of them."""
        _require_onnx()
        threads = threads or torch.get_num_threads()
        d = Path(onnx_dir)
        meta = d / META_FILE
        if not meta.exists():
            raise FisheyeFollowError(f"{d}: no {META_FILE}; write one with fisheye-follow export --out {d}")
        info = json.loads(meta.read_text())
        if info.get("format") != FORMAT:
            raise FisheyeFollowError(f"{meta}: format {info.get('format')!r}, this version reads {FORMAT!r}: "
                                     f"export again (fisheye-follow export --checkpoint C --out {d})")
        self.info = info
        self.cfg = config_from_dict({"model": info["model"]}, str(meta)).model
        self.n_history = int(info["n_history"])
        self.device = torch.device("cpu")
        for f in (ENCODER_FILE, PLANNER_FILE, FRUSTUM_FILE):
            if not (d / f).exists():
                raise FisheyeFollowError(f"{d / f}: missing (re-run fisheye-follow export)")
        self.encoder = _ort_session(d / ENCODER_FILE, threads)
        self.planner = _ort_session(d / PLANNER_FILE, threads)
        self.plan_outputs = info["outputs"]["fusion_planner"]
        self.frustum_index = torch.from_numpy(np.load(d / FRUSTUM_FILE))
        m = self.cfg
        self.grid = BevGrid(m.bev_x_m[0], m.bev_x_m[1], m.bev_y_m[0], m.bev_y_m[1], m.bev_cell_m)

    def encode(self, image: torch.Tensor, keep_filter=None) -> dict:
        """As :meth:`TorchBackend.encode`; a ``keep_filter`` that drops cells has the BEV pooled again, here,
        from the graph's ``cell_features`` and ``depth_prob`` on the cells it keeps."""
        bev, logits, keep, cells, depth_prob = self.encoder.run(
            None, {"image": np.ascontiguousarray(image.cpu().numpy(), np.float32)})
        keep = torch.from_numpy(keep.astype(bool))
        bev = torch.from_numpy(bev)
        dropped = torch.zeros(keep.shape[0], dtype=torch.long)
        if keep_filter is not None:
            lifted = keep_filter(keep)
            dropped = (keep & ~lifted).sum((1, 2))
            if dropped.any():
                keep = lifted
                bev = masked_voxel_pool(torch.from_numpy(cells), torch.from_numpy(depth_prob), keep,
                                        self.frustum_index, self.grid)
        return {"bev": bev, "mask_logits": torch.from_numpy(logits), "keep": keep, "dropped_cells": dropped}

    def fuse_and_plan(self, bev_current, bev_history, history_rel, bev_velocity, velocity_rel,
                      ego_motion=None, bev_velocity_extra=(), velocity_extra_rel=()) -> dict:
        feed = _plan_feed(self.n_history, (bev_current, bev_history, history_rel, bev_velocity, velocity_rel,
                                           ego_motion, bev_velocity_extra, velocity_extra_rel))
        return {k: torch.from_numpy(v) for k, v in zip(self.plan_outputs, self.planner.run(None, feed))}
