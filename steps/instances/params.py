"""Typed parameters of the instance stage (the ``instances:`` config section).

No defaults here: defaults and ranges live in the config schema alone
(``config/schemas/config.schema.yaml``); build these with
``steps.params.build(InstanceParams, config["instances"], "instances")`` from a validated config.
Units are in the comments; docs/instances.md explains each field.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ViewParams:
    """Ranking of the training frames that see an instance (a goal-like view score)."""

    max_views: int  # training views kept per instance, best first (the paper renders 3)
    min_pixels: int  # sensor pixels of the instance a view must show to be a candidate at all
    stride: int  # sensor pixels per scoring pixel per axis (the depth image is sampled every stride-th pixel)
    surface_radius: float  # metres: a back-projected depth pixel within this of a member centre is the instance's
    occlusion_tolerance: float  # metres: a member centre at camera depth <= sensor depth + this is unoccluded
    distance_range: tuple[float, float]  # metres, camera-to-centroid distances scored 1 (goal images: 0.5-2.0)
    distance_falloff: float  # metres, std dev of the Gaussian decay of the distance factor outside that range
    target_coverage: float  # share of the frame's pixels at which the area factor saturates at 1


@dataclass(frozen=True)
class EvaluationParams:
    """Evaluation against the semantic sensor's object ids (never fed back into the method)."""

    min_pixels: int  # a true object counts as seen when some frame shows at least this many sensor pixels of it
    min_share: float  # an instance matches its dominant object when that object has this share of its voting members
    merge_share: float  # an instance merges objects when two or more hold at least this share of its voting members


@dataclass(frozen=True)
class InstanceParams:
    """DBSCAN over the 3D centres of each goal label's Gaussians, then per-instance view ranking."""

    eps: float  # metres, DBSCAN neighbourhood radius
    min_samples: int  # DBSCAN core-point weight: Gaussians (voxel counts) within eps, the point included
    voxel_size: float  # metres: Gaussians are pooled into voxels of this side before DBSCAN (0 = none)
    opacity_floor: float  # Gaussians with sigmoid(logit opacity) below this are not clustered
    min_class_score: float  # Gaussians whose label's class probability is below this are not clustered
    min_gaussians: int  # clusters with fewer Gaussians are dropped
    min_extent: float  # metres: clusters whose largest box side is shorter are dropped
    merge_gap: float  # metres: DBSCAN clusters this near each other merge while the union fits max_extent (0 = no merging)
    max_extent: dict[str, float]  # metres per category: largest horizontal box side a merged instance may reach (absent = no limit)
    split_factor: float  # a cluster wider than max_extent is re-clustered at eps x this, then x this again ...
    split_min_eps: float  # metres: ... down to this eps (0 = no splitting)
    views: ViewParams
    evaluation: EvaluationParams
