"""Typed parameters of the matching stage (the ``matching:`` config section).

No defaults here: defaults and ranges live in the config schema alone
(``config/schemas/config.schema.yaml``); build these with :func:`matching_params` (or
``steps.params.build(MatchingParams, config["matching"], "matching")``) from a validated config.
Units are in the comments; docs/matching.md explains each field.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ..params import ParamsError, build

Extractor = Literal["disk", "sift"]
Matcher = Literal["disk_lightglue", "sift", "random", "oracle"]
MATCHER_EXTRACTOR: dict[str, str | None] = {"disk_lightglue": "disk", "sift": "sift", "random": None, "oracle": None}


@dataclass(frozen=True)
class DiskParams:
    max_keypoints: int  # keypoints kept per image, strongest first (the paper: 2048)
    window_size: int  # pixels, side of the non-maximum suppression window of the heatmap
    score_threshold: float  # heatmap values at or below this are no keypoint


@dataclass(frozen=True)
class SiftParams:
    max_keypoints: int  # OpenCV SIFT nfeatures: the strongest kept (0 = all)
    contrast_threshold: float  # OpenCV contrastThreshold
    edge_threshold: float  # OpenCV edgeThreshold
    sigma: float  # OpenCV sigma of the first octave's Gaussian, pixels


@dataclass(frozen=True)
class FeatureParams:
    """How features are extracted, per image set (renders, goal images)."""

    disk: DiskParams
    sift: SiftParams
    render_max_side: int  # pixels: renders whose longer side exceeds this are resized (area) to it; 0 = as stored
    goal_max_side: int  # pixels: likewise for goal images (stored at 512 x 512)
    descriptor_dtype: Literal["float16", "float32"]  # storage dtype of the descriptors in the feature store


@dataclass(frozen=True)
class FirstPassParams:
    """Cheap ranking of every candidate render: mutual nearest neighbours + ratio test, one matrix product."""

    ratio: float  # a match needs nearest / second-nearest descriptor distance below this (1 = no ratio test)
    mutual: bool  # keep only mutual nearest neighbours
    geometric_top: int  # this many renders with the most matches are re-ranked by the matches' RANSAC F inliers (0: off)
    geometric_threshold: float  # px of the feature images, the inlier threshold of that check
    geometric_iters: int  # MAGSAC iterations at most


@dataclass(frozen=True)
class RescoreParams:
    """Which renders the full matcher (LightGlue, OpenCV SIFT) re-scores."""

    top_k: int  # renders re-scored, best first-pass score first; 0 = every candidate render
    max_per_instance: int  # at most this many of them per instance (0 = no limit)
    escalate_top_k: int  # with the localization unsure, re-score up to this many in all and localize again (0 or <= top_k: never)
    escalate_below: float  # ... unsure: no pose, no fitting candidate, or the chosen view's colour agreement below this

    @property
    def escalates(self) -> bool:
        """Whether an unsure localization can add renders: a budget above ``top_k`` (with ``top_k`` 0
        every render is re-scored already, and a budget at or below ``top_k`` adds none)."""
        return self.top_k > 0 and self.escalate_top_k > self.top_k


@dataclass(frozen=True)
class LightGlueParams:
    depth_confidence: float  # adaptive depth: early stop confidence (-1 = off)
    width_confidence: float  # adaptive width: point pruning confidence (-1 = off)
    filter_threshold: float  # match score threshold


@dataclass(frozen=True)
class GeometryParams:
    """RANSAC fundamental-matrix verification of the re-scored pairs (OpenCV)."""

    verify: bool  # compute the inliers of every re-scored pair (always on when score = inliers)
    threshold: float  # pixels (of the feature images), Sampson-distance threshold of RANSAC
    confidence: float  # RANSAC confidence
    max_iters: int  # RANSAC iterations at most


@dataclass(frozen=True)
class LocalizeParams:
    """Goal localization by the goal camera's pose (steps/matching/localize.py; beyond the paper)."""

    enabled: bool  # select by the localized goal camera's view (False: i_max by Omega alone, the paper)
    min_inliers: int  # PnP RANSAC inliers a pose hypothesis needs
    reprojection_px: float  # pixels of the goal feature image, RANSAC reprojection threshold
    max_iters: int  # RANSAC iterations at most
    confidence: float  # RANSAC confidence
    resolution: int  # px, side of the square map render from a hypothesis (colour check, visibility)
    agreement_blocks: int  # the colour check is the mean NCC over this x this tiles (1: the whole image)
    centre_sigma: float  # the visibility's centre weight: a Gaussian of this x resolution px
    min_visible: float  # weighted pixels the best candidate needs; below, i_max by Omega decides
    prior_power: float  # visibility x p(category)^this ranks the candidates (0: visibility alone)
    min_object_coverage: float  # a candidate fits the goal image when the view shows this share of its projection
    min_frame_coverage: float  # ... and it fills this share of the view (both 0: no fit test, every visible candidate)

    @property
    def checks_fit(self) -> bool:
        return self.min_object_coverage > 0 or self.min_frame_coverage > 0


@dataclass(frozen=True)
class MatchingParams:
    """Goal image vs per-instance renders: features, first pass, re-scoring and the selection i_max."""

    matcher: Matcher
    features: FeatureParams
    first_pass: FirstPassParams
    rescore: RescoreParams
    lightglue: LightGlueParams
    sift_ratio: float  # Lowe's ratio of the sift matcher (OpenCV brute force, 2 nearest neighbours)
    geometry: GeometryParams
    localize: LocalizeParams
    score: Literal["matches", "inliers", "object_inliers"]  # Omega(s): raw matched keypoints, RANSAC inliers, or the inliers on the instance
    object_mask_dilate: int  # px the renders' object masks grow by for score object_inliers
    min_score: int  # an episode whose best Omega is below this selects no instance (-1)
    candidate_fallback: Literal["none", "next_category", "all"]  # candidates when the predicted category has no instance
    top_categories: int  # candidates: the instances of the k most probable categories (1: the paper's, the predicted one)
    use_classifier: bool  # candidates: the predicted category's instances (True) or every instance (False; the workflow then passes no predictions)
    device: Literal["auto", "cpu", "cuda"]  # DISK and LightGlue (auto: cuda when present); the first pass and SIFT run on the CPU

    @property
    def extractor(self) -> str | None:
        """The feature extractor the matcher needs (None: random, oracle)."""
        return MATCHER_EXTRACTOR[self.matcher]

    @property
    def computes_inliers(self) -> bool:
        return self.geometry.verify or self.score in ("inliers", "object_inliers")


def matching_params(config: dict) -> MatchingParams:
    """``MatchingParams`` from a validated config's ``matching:`` section."""
    if "matching" not in config:
        raise ParamsError("config has no 'matching' section (validate the config first: the schema fills it)")
    return build(MatchingParams, config["matching"], "matching")


def matching_device(config: dict) -> str:
    """``matching.device`` of a (validated or job) config, the feature stage's device."""
    device = config.get("matching", {}).get("device")
    if device is None:
        raise ParamsError("config key 'matching.device' is missing (validate the config first: the schema fills it)")
    return device


def feature_params(config: dict) -> FeatureParams:
    """``FeatureParams`` from a validated config's ``matching.features`` section."""
    section = config.get("matching", {})
    if "features" not in section:
        raise ParamsError("config has no 'matching.features' section (validate the config first)")
    return build(FeatureParams, section["features"], "matching.features")
