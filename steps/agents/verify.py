"""Goal verification on arrival (beyond the paper; IEVE verifies this way in the episodic setting).

When the GaussNav agent reaches the stop region of a candidate and faces it, it matches its own
live RGB frame against the episode's goal image with the matching stage's extractor and matcher
(DISK + LightGlue by default; SIFT when ``matching.matcher`` is ``sift``) and counts the RANSAC
fundamental-matrix inliers (``matching.geometry``). At or above ``navigation.verify.min_inliers``
the candidate is accepted (STOP); below it the agent goes on to the next instance of the match
ranking (``goal_candidates.csv``), at most ``max_candidates`` in all, and stops at the last one
unverified. Goal-image features are extracted once per goal image, as the features stage does
(``matching.features.goal_max_side``); the live frame is resized to ``max_side`` first (the
renders' scale).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..datasets.goal_images import read_goal_images
from ..device import resolve_device
from ..matching.features import Features, make_extractor, resize_to_max_side
from ..matching.pairs import LightGlueScorer, SiftScorer, fundamental_inliers
from ..matching.params import MatchingParams


@dataclass(frozen=True)
class VerifyParams:
    """The ``navigation.verify`` config section (defaults in the schema)."""

    enabled: bool  # verify on arrival and fall back to the next-ranked candidate
    min_inliers: int  # RANSAC inliers (live frame vs goal image) that accept a candidate
    max_candidates: int  # candidates tried at most; the last is accepted unverified
    max_side: int  # px, the live frame's longer side before feature extraction

    def __post_init__(self) -> None:
        if self.max_candidates < 1:
            raise ValueError(f"navigation.verify.max_candidates must be at least 1, got {self.max_candidates}")


class GoalVerifier:
    """``score(episode_id, rgb) -> inliers`` of a live frame against the episode's goal image."""

    def __init__(self, params: VerifyParams, matching: MatchingParams, goal_images: Path, seed: int = 0):
        self.params = params
        self.matching = matching
        self.seed = seed
        self.extractor_name = matching.extractor or "disk"  # random / oracle matchers: DISK + LightGlue
        device = resolve_device(matching.device, "matching.device")
        self.extractor = make_extractor(self.extractor_name, matching.features, device)
        self.scorer = SiftScorer(matching.sift_ratio) if self.extractor_name == "sift" \
            else LightGlueScorer(matching.lightglue, device)
        self.goals = read_goal_images(goal_images)
        self._goal_features: dict[int, Features] = {}

    def goal_features(self, episode_id: str) -> Features:
        index = self.goals.goal_index_of(str(episode_id))
        if index not in self._goal_features:
            image = resize_to_max_side(self.goals.images[index], self.matching.features.goal_max_side)
            self._goal_features[index] = self.extractor(image)
        return self._goal_features[index]

    def score(self, episode_id: str, rgb: np.ndarray) -> int:
        """RANSAC F inliers between the goal image of ``episode_id`` and ``rgb`` (uint8 [H, W, 3])."""
        goal = self.goal_features(episode_id)
        live = self.extractor(resize_to_max_side(np.ascontiguousarray(rgb[..., :3]), self.params.max_side))
        pairs = self.scorer(goal, live)  # [M, 2]
        if len(pairs) == 0:
            return 0
        return int(fundamental_inliers(goal.keypoints[pairs[:, 0]], live.keypoints[pairs[:, 1]],
                                       self.matching.geometry, seed=self.seed))
