"""Typed hyper-parameters of Semantic Gaussian construction (the ``mapping:`` config section).

Defaults and ranges live in the schema (``config/schemas/config.schema.yaml``) only:
``mapping_params(config)`` fills these dataclasses from a validated config with
:func:`steps.params.build`. Units are in the comments; docs/mapping.md explains each field.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ..params import as_dict, build

SegmentationSource = Literal["gt", "noisy", "maskrcnn"]
WindowSelection = Literal["overlap", "recent"]
ColourMask = Literal["valid_depth", "all"]


@dataclass(frozen=True)
class NoiseParams:
    """The seeded noise model of ``segmentation.source: noisy`` (applied per goal instance)."""

    boundary_px: int  # max erosion / dilation of each instance mask, pixels at full resolution
    miss_rate: float  # probability that an instance is missed (becomes background)
    spurious_rate: float  # mean number (Poisson) of spurious blobs per frame
    spurious_size: tuple[float, float]  # blob semi-axes as a fraction of the image side
    confusion_rate: float  # probability that an instance is given another goal class


@dataclass(frozen=True)
class MaskRCNNParams:
    """torchvision Mask R-CNN (ResNet-50 FPN, COCO) for ``segmentation.source: maskrcnn``."""

    weights: str  # local state-dict file; never downloaded
    score_threshold: float  # detections with a lower score are dropped (the public code's value)
    mask_threshold: float  # a pixel belongs to a detection where its mask probability is above this
    min_size: int  # px, the model's internal resize of the shorter image side
    max_size: int  # px, the model's internal resize cap of the longer side
    device: str  # auto | cpu | cuda


@dataclass(frozen=True)
class SegmentationParams:
    source: SegmentationSource
    seed: int  # added to the master seed for the noisy source
    noise: NoiseParams
    maskrcnn: MaskRCNNParams


@dataclass(frozen=True)
class LossWeights:
    colour: float  # weight of the colour term (SplaTAM mapping: 0.5)
    colour_l1_share: float  # colour term = share * L1 + (1 - share) * (1 - SSIM)
    depth: float  # weight of the depth L1 (metres) over valid depth pixels
    semantic: float  # weight of the semantic cross-entropy
    colour_mask: ColourMask  # pixels the colour term averages over


@dataclass(frozen=True)
class LearningRates:
    """Adam learning rates per unit of the stored parameter. Colours and opacities are SplaTAM's /
    the public GaussNav code's; means and log radii are 5x theirs (1e-4, 1e-3): with the CPU budget's
    30 steps per keyframe their values left held-out depth L1 at 7.7 cm against 5.6 cm (docs/mapping.md)."""

    means: float  # metres
    colours: float
    logit_opacities: float
    log_radii: float
    semantic_logits: float


@dataclass(frozen=True)
class DensifyParams:
    silhouette_threshold: float  # densify where the rendered silhouette S is below this
    depth_error_factor: float  # ... or where D < D^ and |D - D^| > min(factor * median |D - D^|, cap)
    depth_error_cap: float  # metres; cap of that threshold (a deviation, see densify.py); .inf = the paper's
    pixel_stride: int  # one new Gaussian per stride x stride block of mask pixels (radius x stride)
    init_opacity: float  # opacity of a new Gaussian
    init_label_logit: float  # semantic logit of the segmented class (others 0)


@dataclass(frozen=True)
class MappingParams:
    downsample: int  # sensor pixels per mapping pixel along each axis (480x640 -> 120x160); fit and evaluation resolution
    keyframe_every: int  # every k-th training frame is a keyframe (densified and optimised)
    holdout_every: int  # every m-th frame (index % m == m // 2) is held out for evaluation; 0 = none
    holdout_min_coverage: float  # a held-out candidate needs this share of its pixels seen by training frames
    holdout_min_valid: float  # ... and at least this share of valid depth pixels (not facing a wall < 0.5 m away)
    min_valid_fraction: float  # frames with less valid depth are not fitted (nothing to densify or supervise)
    max_frames: int  # use only the first n frames of the store (0 = all); for tests and quick looks
    iterations: int  # optimisation steps after each keyframe's densification
    first_iterations: int  # optimisation steps after the first keyframe
    window_size: int  # keyframes an update samples from (the current one included)
    window_selection: WindowSelection  # overlap: most co-visible keyframes; recent: the latest
    current_frame_share: float  # fraction of the update steps that render the current keyframe
    final_iterations: int  # steps over random training keyframes after the last keyframe
    semantic_every: int  # the semantic term (and channels, ~+50% raster cost) enter every k-th step
    near: float  # metres, rasterizer near plane
    overlap_pixels: int  # depth pixels of a keyframe projected to score co-visibility
    adam_eps: float
    max_loss: float  # a step whose loss is non-finite or above this stops the stage
    seed: int  # added to the master seed
    device: str  # auto (cuda if present) | cpu | cuda
    eval_train_frames: int  # training frames re-rendered for the quality table's train rows
    figure_frames: int  # held-out frames shown in the quality PNG
    loss: LossWeights
    lr: LearningRates
    densify: DensifyParams
    segmentation: SegmentationParams


def mapping_params(config: dict) -> MappingParams:
    """MappingParams from the validated config's ``mapping`` section."""
    return build(MappingParams, config["mapping"], "mapping")


def params_dict(p: MappingParams) -> dict:
    """Plain-JSON form of the parameters (stored in checkpoints)."""
    return as_dict(p)
