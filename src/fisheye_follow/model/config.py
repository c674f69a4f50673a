"""Model and training configuration as plain data, loaded from YAML files in ``configs/``.

A config file has two sections, ``model`` and ``train``; missing keys take the defaults below;
unknown keys are an error (a typo must not silently fall back to a default).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, is_dataclass
from pathlib import Path

import yaml

from ..errors import FisheyeFollowError


@dataclass(frozen=True)
class ModelConfig:
    image_size: tuple[int, int] = (256, 160)  # (W, H) the network reads; the camera model is resized exactly
    backbone: str = "efficientnet-b0"
    feature_stride: int = 4  # the fused feature map is H / stride x W / stride (paper: 4)
    feature_channels: int = 64
    depth_min_m: float = 1.0
    depth_step_m: float = 0.5
    depth_bins: int = 48
    mask_threshold: float = 0.5  # tau
    use_mask: bool = True  # False: the "no semantic mask" ablation lifts every cell
    bev_x_m: tuple[float, float] = (-6.0, 26.0)
    bev_y_m: tuple[float, float] = (-16.0, 16.0)
    bev_cell_m: float = 0.5
    bev_channels: int = 32  # after the 1x1 reduction of the pooled BEV
    frame_embedding: int = 256  # encoded BEV of one frame, flattened
    fusion_hidden: int = 256  # temporal GRU
    planner_hidden: int = 128  # waypoint GRU (paper: 128)
    n_waypoints: int = 10
    n_history: int = 3  # N history frames (paper: 3)
    sampler: str = "dynamic"  # dynamic | fixed | single
    sampler_sigma_m: float = 1.0
    fixed_interval_s: float = 0.5  # fixed-interval sampler and the velocity head's partner frame
    velocity_interval_s: float = 0.5
    # more past frames the velocity head reads besides the one velocity_interval_s earlier (s before the
    # current frame, in this order); empty: the paper's two frames. Several frames show the lead's
    # acceleration as well as its speed (BENCHMARKS.md, "A velocity head on more frames")
    velocity_extra_s: tuple[float, ...] = ()
    perception_only: bool = False  # the multi-stage baseline's first stage: no planning head
    planner_ego_motion: bool = False  # the planner also sees the odometry speed and yaw rate

    @property
    def feature_size(self) -> tuple[int, int]:
        """(Hf, Wf) of the fused feature map."""
        w, h = self.image_size
        return h // self.feature_stride, w // self.feature_stride


def frames_back(interval_s: float, dt_s: float, at_least: int = 0) -> int:
    """The number of frames ``dt_s`` apart that ``interval_s`` reaches back (at least ``at_least``; 0: the
    current frame itself): the one rounding of every interval of :class:`ModelConfig` into frames, for
    training clips, the streaming engine and the velocity head's refit alike."""
    return max(at_least, int(round(interval_s / dt_s)))


@dataclass(frozen=True)
class TrainConfig:
    steps: int = 3000
    batch_clips: int = 2  # clips per optimiser step
    clip_current: int = 6  # consecutive "current" frames per clip; their histories are loaded with them
    lr: float = 1e-3
    backbone_lr_scale: float = 1.0
    init_from: str = ""  # start from this checkpoint's weights (new parameters keep their initialisation)
    train_only: tuple = ()  # parameter-name prefixes to train; the rest is frozen (empty: train all)
    freeze_bn_stats: bool = False  # every BatchNorm normalises with its running statistics, which stay as
    # loaded (its scale and shift still train): for fine-tunes (needs init_from) on small batches of
    # correlated frames
    weight_decay: float = 1e-4
    warmup_steps: int = 100
    grad_clip: float = 5.0
    amp: str = "auto"  # auto | bf16 | fp16 | off
    seed: int = 0
    workers: int = 2
    log_every: int = 20
    eval_every: int = 500
    checkpoint_every: int = 250
    gt_mask_steps: int = 800  # lift with the ground-truth mask for the first steps, then fade it out
    gt_mask_fade_steps: int | None = None  # over this many steps (None: as many again; 0: switch at once)
    lead_position_noise_m: float = 0.2  # noise on the label lead positions fed to the sampler in training
    lead_position_noise_corr_s: float = 0.0  # its correlation time (AR(1)); 0: drawn afresh each frame, as every
    # shipped network was trained. Fresh noise adds to the distance the lead seems to travel, and the sampler
    # then picks a history about 5 frames back where the engine, on the network's smooth estimates, picks one
    # 11 back (BENCHMARKS.md, "The pose head fitted on the engine's states"); 2 s gives 10.3
    speed_augment_std_mps: float = 0.0  # counterfactual ego-speed offsets with re-planned labels (0: off)
    speed_augment_prob: float = 0.5  # share of training samples that get one
    lambda_w: float = 1.0
    lambda_p: float = 0.5
    lambda_v: float = 0.5
    lambda_d: float = 0.5
    lambda_s: float = 2.0
    mask_pos_weight: float = 5.0  # BCE weight of lead cells (the lead is a small part of the image)


@dataclass(frozen=True)
class Config:
    model: ModelConfig = field(default_factory=ModelConfig)
    train: TrainConfig = field(default_factory=TrainConfig)

    def to_dict(self) -> dict:
        return asdict(self)


def _build(cls, data: dict, where: str):
    if data is None:
        return cls()
    if not isinstance(data, dict):
        raise FisheyeFollowError(f"{where}: expected a mapping, got {type(data).__name__}")
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise FisheyeFollowError(f"{where}: unknown keys {unknown}; known: {sorted(known)}")
    kwargs = {}
    for k, v in data.items():
        default = getattr(cls(), k)
        if isinstance(default, tuple):
            v = tuple(v)
        elif isinstance(default, bool):
            if not isinstance(v, bool):
                raise FisheyeFollowError(f"{where}.{k}: expected true/false, got {v!r}")
        elif isinstance(default, (int, float)) and not isinstance(v, (int, float)):
            raise FisheyeFollowError(f"{where}.{k}: expected a number, got {v!r}")
        elif isinstance(default, int) and not isinstance(default, bool) and isinstance(v, float) and v != int(v):
            raise FisheyeFollowError(f"{where}.{k}: expected an integer, got {v!r}")
        elif isinstance(default, int) and not isinstance(default, bool):
            v = int(v)
        kwargs[k] = v
    return cls(**kwargs)


def config_from_dict(data: dict, where: str = "config") -> Config:
    data = data or {}
    unknown = sorted(set(data) - {"model", "train"})
    if unknown:
        raise FisheyeFollowError(f"{where}: unknown sections {unknown}; expected 'model' and 'train'")
    cfg = Config(model=_build(ModelConfig, data.get("model"), f"{where}:model"),
                 train=_build(TrainConfig, data.get("train"), f"{where}:train"))
    if cfg.model.sampler not in ("dynamic", "fixed", "single"):
        raise FisheyeFollowError(f"{where}:model.sampler must be dynamic, fixed or single")
    extra = cfg.model.velocity_extra_s
    if any(not x > 0 for x in extra) or len(set(extra) | {cfg.model.velocity_interval_s}) != len(extra) + 1:
        raise FisheyeFollowError(f"{where}:model.velocity_extra_s {list(extra)}: intervals must be > 0, distinct "
                                 "and not velocity_interval_s")
    w, h = cfg.model.image_size
    if w % 32 or h % 32:
        raise FisheyeFollowError(f"{where}:model.image_size {w}x{h}: both must be multiples of 32")
    if cfg.train.freeze_bn_stats and not cfg.train.init_from:
        raise FisheyeFollowError(f"{where}:train.freeze_bn_stats keeps the loaded BatchNorm statistics; "
                                 "it needs train.init_from (from scratch they would stay at their initial values)")
    return cfg


def load_config(path: str | Path) -> Config:
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise FisheyeFollowError(f"{path}: config file not found") from None
    except yaml.YAMLError as exc:
        raise FisheyeFollowError(f"{path}: not valid YAML ({exc})") from None
    return config_from_dict(data, str(path))


def as_plain(obj):
    """Dataclasses -> dicts, tuples -> lists (for YAML/JSON)."""
    if is_dataclass(obj):
        return {k: as_plain(v) for k, v in asdict(obj).items()}
    if isinstance(obj, (tuple, list)):
        return [as_plain(v) for v in obj]
    if isinstance(obj, dict):
        return {k: as_plain(v) for k, v in obj.items()}
    return obj
