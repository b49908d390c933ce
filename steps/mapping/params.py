"""Typed hyper-parameters of Semantic Gaussian construction (the ``mapping:`` config section).

Every field has a CPU-sized default; ``mapping_params(config)`` reads ``config.get("mapping", {})``
over these defaults, so the stage runs before the section exists in ``config/config.yaml``.
Units are in the comments. docs/mapping.md explains each one.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Literal

SegmentationSource = Literal["gt", "noisy", "maskrcnn"]
WindowSelection = Literal["overlap", "recent"]
ColourMask = Literal["valid_depth", "all"]


@dataclass(frozen=True)
class NoiseParams:
    """The seeded noise model of ``segmentation.source: noisy`` (applied per goal instance)."""

    boundary_px: int = 3  # max erosion / dilation of each instance mask, pixels at full resolution
    miss_rate: float = 0.1  # probability that an instance is missed (becomes background)
    spurious_rate: float = 0.2  # mean number (Poisson) of spurious blobs per frame
    spurious_size: tuple[float, float] = (0.05, 0.15)  # blob semi-axes as a fraction of the image side
    confusion_rate: float = 0.1  # probability that an instance is given another goal class


@dataclass(frozen=True)
class MaskRCNNParams:
    """torchvision Mask R-CNN (ResNet-50 FPN, COCO) for ``segmentation.source: maskrcnn``."""

    weights: str = "data/weights/maskrcnn_resnet50_fpn_coco.pth"  # local state-dict file; never downloaded
    score_threshold: float = 0.6  # detections with a lower score are dropped (the public code's value)
    mask_threshold: float = 0.5  # a pixel belongs to a detection where its mask probability is above this
    min_size: int = 480  # px, the model's internal resize of the shorter image side
    max_size: int = 640  # px, the model's internal resize cap of the longer side
    device: str = "auto"  # auto | cpu | cuda


@dataclass(frozen=True)
class SegmentationParams:
    source: SegmentationSource = "gt"
    seed: int = 0  # added to the master seed for the noisy source
    noise: NoiseParams = field(default_factory=NoiseParams)
    maskrcnn: MaskRCNNParams = field(default_factory=MaskRCNNParams)


@dataclass(frozen=True)
class LossWeights:
    colour: float = 0.5  # weight of the colour term (SplaTAM mapping: 0.5)
    colour_l1_share: float = 0.8  # colour term = share * L1 + (1 - share) * (1 - SSIM)
    depth: float = 1.0  # weight of the depth L1 (metres) over valid depth pixels
    semantic: float = 0.05  # weight of the semantic cross-entropy
    colour_mask: ColourMask = "valid_depth"  # pixels the colour term averages over


@dataclass(frozen=True)
class LearningRates:
    """Adam learning rates per unit of the stored parameter. Colours and opacities are SplaTAM's /
    the public GaussNav code's; means and log radii are 5x theirs (1e-4, 1e-3): with the CPU budget's
    30 steps per keyframe their values left held-out depth L1 at 7.7 cm against 5.6 cm (docs/mapping.md)."""

    means: float = 5e-4  # metres
    colours: float = 2.5e-3
    logit_opacities: float = 0.05
    log_radii: float = 5e-3
    semantic_logits: float = 0.02


@dataclass(frozen=True)
class DensifyParams:
    silhouette_threshold: float = 0.5  # densify where the rendered silhouette S is below this
    depth_error_factor: float = 50.0  # ... or where D < D^ and |D - D^| > min(factor * median |D - D^|, cap)
    depth_error_cap: float = 0.04  # metres; cap of that threshold (a deviation, see densify.py); .inf = the paper's
    pixel_stride: int = 1  # one new Gaussian per stride x stride block of mask pixels (radius x stride)
    init_opacity: float = 0.5  # opacity of a new Gaussian
    init_label_logit: float = 3.0  # semantic logit of the segmented class (others 0)


@dataclass(frozen=True)
class MappingParams:
    downsample: int = 4  # sensor pixels per mapping pixel along each axis (480x640 -> 120x160); fit and evaluation resolution
    keyframe_every: int = 1  # every k-th training frame is a keyframe (densified and optimised)
    holdout_every: int = 8  # every m-th frame (index % m == m // 2) is held out for evaluation; 0 = none
    holdout_min_coverage: float = 0.98  # a held-out candidate needs this share of its pixels seen by training frames
    holdout_min_valid: float = 0.5  # ... and at least this share of valid depth pixels (not facing a wall < 0.5 m away)
    min_valid_fraction: float = 0.05  # frames with less valid depth are not fitted (nothing to densify or supervise)
    max_frames: int = 0  # use only the first n frames of the store (0 = all); for tests and quick looks
    iterations: int = 30  # optimisation steps after each keyframe's densification
    first_iterations: int = 80  # optimisation steps after the first keyframe
    window_size: int = 8  # keyframes an update samples from (the current one included)
    window_selection: WindowSelection = "overlap"  # overlap: most co-visible keyframes; recent: the latest
    current_frame_share: float = 0.3  # fraction of the update steps that render the current keyframe
    final_iterations: int = 600  # steps over random training keyframes after the last keyframe
    semantic_every: int = 2  # the semantic term (and channels, ~+50% raster cost) enter every k-th step
    near: float = 0.01  # metres, rasterizer near plane
    overlap_pixels: int = 400  # depth pixels of a keyframe projected to score co-visibility
    adam_eps: float = 1e-15
    max_loss: float = 50.0  # a step whose loss is non-finite or above this stops the stage
    seed: int = 0  # added to the master seed
    device: str = "auto"  # auto (cuda if present) | cpu | cuda
    eval_train_frames: int = 16  # training frames re-rendered for the quality table's train rows
    figure_frames: int = 4  # held-out frames shown in the quality PNG
    loss: LossWeights = field(default_factory=LossWeights)
    lr: LearningRates = field(default_factory=LearningRates)
    densify: DensifyParams = field(default_factory=DensifyParams)
    segmentation: SegmentationParams = field(default_factory=SegmentationParams)


def _build(cls, values: dict[str, Any], where: str):
    """Instantiate a (nested) dataclass from a dict, rejecting unknown keys with their path."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise ValueError(f"config key '{where}.{unknown[0]}' is not a mapping parameter "
                         f"(known: {sorted(fields)})")
    kwargs: dict[str, Any] = {}
    for name, value in values.items():
        default = getattr(cls(), name)
        if dataclasses.is_dataclass(default):
            if not isinstance(value, dict):
                raise ValueError(f"config key '{where}.{name}' must be a mapping")
            kwargs[name] = _build(type(default), value, f"{where}.{name}")
        elif isinstance(default, tuple):
            kwargs[name] = tuple(value)
        elif isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            kwargs[name] = float(value)
        else:
            kwargs[name] = value
    return cls(**kwargs)


def mapping_params(config: dict) -> MappingParams:
    """MappingParams from ``config["mapping"]`` (missing keys take the defaults above)."""
    params = _build(MappingParams, dict(config.get("mapping", {}) or {}), "mapping")
    validate_params(params)
    return params


def validate_params(p: MappingParams) -> None:
    checks = [
        (p.downsample >= 1, "mapping.downsample must be >= 1"),
        (p.keyframe_every >= 1, "mapping.keyframe_every must be >= 1"),
        (p.holdout_every == 0 or p.holdout_every >= 2, "mapping.holdout_every must be 0 or >= 2"),
        (p.iterations >= 0 and p.first_iterations >= 0 and p.final_iterations >= 0,
         "mapping iterations must be >= 0"),
        (0 <= p.holdout_min_coverage <= 1, "mapping.holdout_min_coverage must be in [0, 1]"),
        (0 <= p.holdout_min_valid <= 1, "mapping.holdout_min_valid must be in [0, 1]"),
        (0 <= p.min_valid_fraction <= 1, "mapping.min_valid_fraction must be in [0, 1]"),
        (p.window_size >= 1, "mapping.window_size must be >= 1"),
        (0 <= p.current_frame_share <= 1, "mapping.current_frame_share must be in [0, 1]"),
        (p.semantic_every >= 1, "mapping.semantic_every must be >= 1"),
        (p.densify.pixel_stride >= 1, "mapping.densify.pixel_stride must be >= 1"),
        (0 < p.densify.init_opacity < 1, "mapping.densify.init_opacity must be in (0, 1)"),
        (p.max_loss > 0, "mapping.max_loss must be > 0"),
        (p.segmentation.source in ("gt", "noisy", "maskrcnn"),
         "mapping.segmentation.source must be gt, noisy or maskrcnn"),
        (p.window_selection in ("overlap", "recent"), "mapping.window_selection must be overlap or recent"),
        (p.loss.colour_mask in ("valid_depth", "all"), "mapping.loss.colour_mask must be valid_depth or all"),
        (p.device in ("auto", "cpu", "cuda"), "mapping.device must be auto, cpu or cuda"),
    ]
    for ok, message in checks:
        if not ok:
            raise ValueError(message)


def params_dict(p: MappingParams) -> dict:
    """Plain-JSON form of the parameters (stored in checkpoints)."""
    return dataclasses.asdict(p)
