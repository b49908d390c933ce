"""The four matchers behind one interface: ``matcher.match(episode) -> EpisodeMatch``.

- ``disk_lightglue`` and ``sift`` (:class:`FeatureMatcher`): the goal image's cached features
  against every render of every candidate instance. A first pass (mutual nearest neighbours +
  ratio test, one matrix product per pair) ranks the renders; the full matcher (LightGlue /
  OpenCV SIFT ratio test) re-scores the top ``rescore.top_k`` (all with 0); i_max follows
  (:func:`steps.matching.selection.select_instance`). With ``localize.enabled`` the re-scored
  matches localize the goal camera in the map and the candidate centred in its view is selected
  instead, among the candidates that fit the goal image where any does (:mod:`steps.matching.localize`;
  i_max when no pose or no visible candidate is found). With ``rescore.escalate_top_k``, an
  unsure localization re-scores more renders and localizes again (:meth:`FeatureMatcher.unsure`).
- ``random`` (:class:`RandomMatcher`): a candidate instance drawn uniformly, seeded by
  (seed, scene, episode id).
- ``oracle`` (:class:`OracleMatcher`, evaluation only): the true instance of the goal object, from
  an explicit table (goal_object_id -> instance) that nothing else in the stage reads.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..device import resolve_device
from ..geometry import intrinsics
from .feature_store import FeatureStore
from .features import Features
from .first_pass import DescriptorBank, first_pass_many, normalized
from .localize import GoalLocalizer, Localization
from .pairs import LightGlueScorer, SiftScorer, first_pass_inliers, fundamental_inlier_mask, points_on_mask
from .params import MatchingParams
from .selection import (
    NO_INSTANCE,
    RenderRow,
    Selection,
    first_pass_order,
    rank_instances,
    rank_by_visibility,
    rescore_choice,
    select_instance,
    weigh_by_prior,
)

# statuses of an episode's selection (selections.csv ``status``)
OK = "ok"
NO_CANDIDATES = "no_candidates"  # no candidate instance (e.g. the predicted category has none)
NO_CANDIDATE_RENDERS = "no_candidate_renders"  # candidates, but none of them has a render
NO_GOAL_KEYPOINTS = "no_goal_keypoints"  # the goal image gave no keypoints: nothing to match
BELOW_MIN_SCORE = "below_min_score"  # the best Omega is below matching.min_score
ORACLE_UNKNOWN_OBJECT = "oracle_unknown_object"  # the goal object is not in the oracle table
ORACLE_NO_INSTANCE = "oracle_no_instance"  # the table says the goal object has no instance


@dataclass(frozen=True)
class Episode:
    episode_id: str
    goal_index: int  # row of its goal image in goal_images.h5 / the goal feature store
    goal_object_id: str
    category: str  # the category the candidates belong to ("" when the classifier is off)
    candidates: tuple[int, ...]  # candidate instance ids, ascending
    prior: tuple[float, ...] = ()  # the classifier's probability of each candidate's category (() = none)


@dataclass
class EpisodeMatch:
    selection: Selection
    rows: list[RenderRow]  # one per candidate render (empty for random / oracle)
    status: str
    goal_keypoints: int  # -1 where no features are used
    ranking: tuple[int, ...] = ()  # candidate instances best first (feature matchers); see ranked()
    localization: Localization | None = None  # the goal camera's pose and the candidates' visibility (matching.localize)
    selected_by: str = ""  # "localization" | "matches" (feature matchers); "" otherwise
    escalated: bool = False  # more renders were re-scored because the localization was unsure (rescore.escalate_top_k)

    def ranked(self) -> list[int]:
        """Instances best first, the selection first (a verifying agent's fallbacks); [] when none was selected."""
        if self.selection.instance == NO_INSTANCE:
            return []
        return list(self.ranking) or [self.selection.instance]


class Matcher(Protocol):
    name: str

    def match(self, episode: Episode) -> EpisodeMatch: ...


def stable_seed(*parts: object) -> int:
    """A 63-bit seed that is a pure function of ``parts`` (not of Python's hash salt)."""
    return int.from_bytes(hashlib.sha256(":".join(str(p) for p in parts).encode()).digest()[:8], "big") >> 1


class FeatureMatcher:
    """First pass over every candidate render, full matcher on the chosen few, i_max; then, with a
    localizer, the goal camera's pose and the candidate most visible at the centre of its view."""

    def __init__(self, params: MatchingParams, goals: FeatureStore, renders: FeatureStore,
                 render_instances: np.ndarray, seed: int, object_masks: np.ndarray | None = None,
                 localizer: GoalLocalizer | None = None, goal_thumbnails: np.ndarray | None = None,
                 goal_hfov: np.ndarray | None = None):
        """``object_masks`` (bool [R, H, W], the stored renders' pixels of their instance) are needed
        for ``score: object_inliers``; ``localizer``, ``goal_thumbnails`` (float32 [G, S, S, 3], the
        goal images at the localizer's resolution) and ``goal_hfov`` (degrees [G]) for
        ``localize.enabled``."""
        if params.score == "object_inliers" and object_masks is None:
            raise ValueError("matching.score object_inliers needs the renders' object masks")
        if params.localize.enabled and (localizer is None or goal_thumbnails is None or goal_hfov is None):
            raise ValueError("matching.localize.enabled needs a localizer, the goal thumbnails and the goal hfov")
        self.localizer = localizer
        self.goal_thumbnails = goal_thumbnails
        self.goal_hfov = goal_hfov
        self.object_masks = object_masks
        self.name = params.matcher
        self.params = params
        self.goals = goals
        self.renders = renders
        self.seed = seed
        self.scorer = LightGlueScorer(params.lightglue, resolve_device(params.device, "matching.device")) \
            if params.matcher == "disk_lightglue" \
            else SiftScorer(params.sift_ratio)
        self.renders_of: dict[int, list[int]] = {}
        for r, instance in enumerate(np.asarray(render_instances).tolist()):
            self.renders_of.setdefault(int(instance), []).append(r)
        self._bank: DescriptorBank | None = None  # every render's unit descriptors, made once per scene

    @property
    def bank(self) -> DescriptorBank:
        if self._bank is None:
            self._bank = DescriptorBank.of([self.renders.features(r).descriptors for r in range(len(self.renders))])
        return self._bank

    def goal_intrinsics(self, goal_index: int) -> tuple[np.ndarray, int]:
        """(pinhole [3, 3], width px) of goal image ``goal_index``'s feature image, from its hfov."""
        w, h = (int(v) for v in self.goals.image_size[goal_index])
        return intrinsics(w, h, float(self.goal_hfov[goal_index])), w

    def prepare(self) -> None:
        """Per-scene setup, timed apart from the episodes: normalise every render's descriptors, and
        run the first pass once so that its kernel is compiled (or loaded from numba's cache) now."""
        goal = next((g for g in range(len(self.goals)) if len(self.goals.features(g))), None)
        render = next((r for r in range(len(self.renders)) if len(self.renders.features(r))), None)
        if goal is not None and render is not None:
            first_pass_many(normalized(self.goals.features(goal).descriptors), self.bank, [render],
                            self.params.first_pass.ratio, self.params.first_pass.mutual)

    def rank_geometrically(self, goal: Features, rows: list[RenderRow], first: list[np.ndarray]) -> None:
        """Set ``first_pass_inliers`` of the ``geometric_top`` rows with the most first-pass matches:
        the RANSAC F inliers of those matches. Most first-pass matches of a render from another
        room are chance pairs of similar texture, scattered with no common epipolar geometry; a
        render that sees the goal image's scene keeps a consistent set."""
        fp = self.params.first_pass
        for k in first_pass_order(rows)[:fp.geometric_top]:  # by count: no row has inliers yet
            pairs = first[k]
            render = self.renders.features(rows[k].render)
            rows[k].first_pass_inliers = first_pass_inliers(goal.keypoints[pairs[:, 0]], render.keypoints[pairs[:, 1]],
                                                            fp.geometric_threshold, fp.geometric_iters, self.seed)

    def match(self, episode: Episode) -> EpisodeMatch:
        p = self.params
        goal = self.goals.features(episode.goal_index)
        renders = [(r, i) for i in episode.candidates for r in self.renders_of.get(i, [])]
        if not episode.candidates:
            return EpisodeMatch(Selection(NO_INSTANCE, -1, -1), [], NO_CANDIDATES, len(goal))
        if len(goal) == 0:
            rows = [RenderRow(r, i, 0) for r, i in renders]
            return EpisodeMatch(Selection(NO_INSTANCE, -1, -1), rows, NO_GOAL_KEYPOINTS, 0)
        if not renders:
            return EpisodeMatch(Selection(NO_INSTANCE, -1, -1), [], NO_CANDIDATE_RENDERS, len(goal))
        goal_unit = normalized(goal.descriptors)  # [Ng, D]
        first = first_pass_many(goal_unit, self.bank, [r for r, _ in renders], p.first_pass.ratio,
                                p.first_pass.mutual)  # [M, 2] index pairs per render
        rows = [RenderRow(r, i, int(pairs.shape[0])) for (r, i), pairs in zip(renders, first)]
        if p.first_pass.geometric_top:
            self.rank_geometrically(goal, rows, first)
        correspondences: list = []  # (render, world points [M, 3], goal pixels [M, 2]) of the re-scored pairs
        self.rescore(goal, rows, rescore_choice(rows, p.rescore.top_k, p.rescore.max_per_instance), correspondences)
        localization = self.localize_goal(episode, correspondences)
        escalated = False
        if p.rescore.escalates and self.localizer is not None and self.unsure(localization):
            # the same choice with a larger budget: its first top_k are the pairs already re-scored,
            # so the result equals that of re-scoring escalate_top_k in the first place
            more = [k for k in rescore_choice(rows, p.rescore.escalate_top_k, p.rescore.max_per_instance)
                    if not rows[k].rescored]
            if more:
                self.rescore(goal, rows, more, correspondences)
                localization = self.localize_goal(episode, correspondences)
                escalated = True
        selection = select_instance(rows, p.score)
        if selection.instance != NO_INSTANCE and selection.best < p.min_score:
            return EpisodeMatch(Selection(NO_INSTANCE, selection.best, selection.second), rows, BELOW_MIN_SCORE,
                                len(goal), escalated=escalated)
        ranking = rank_instances(rows, p.score, selection.instance)
        selected_by = "matches"
        if localization is not None:
            # the candidates that fit the goal image (if any), weighted by the classifier's prior
            weighted = weigh_by_prior(localization.selectable(), dict(zip(episode.candidates, episode.prior)),
                                      p.localize.prior_power)
            by_view = rank_by_visibility(weighted, p.localize.min_visible)
            if by_view:
                ranking = by_view + [i for i in ranking if i not in by_view]
                selection = selection_of(rows, p.score, ranking[0])
                selected_by = "localization"
        return EpisodeMatch(selection, rows, OK, len(goal), tuple(ranking), localization, selected_by, escalated)

    def rescore(self, goal: Features, rows: list[RenderRow], chosen: list[int], correspondences: list) -> None:
        """Re-score the rows at positions ``chosen`` with the full matcher (their ``matches``,
        ``inliers``, ``object_inliers``) and, with a localizer, append each pair's lifted
        correspondences (render, world points [M, 3], goal pixels [M, 2]) to ``correspondences``."""
        p = self.params
        renders = [self.renders.features(rows[k].render) for k in chosen]
        for k, render, pairs in zip(chosen, renders, self.scorer.many(goal, renders)):  # pairs [M, 2]
            row = rows[k]
            row.matches = int(pairs.shape[0])
            row.rescored = True
            points = render.keypoints[pairs[:, 1]]  # [M, 2] (x, y) in the render's feature image
            if p.computes_inliers:
                inlier = fundamental_inlier_mask(goal.keypoints[pairs[:, 0]], points, p.geometry, seed=self.seed)
                row.inliers = int(inlier.sum())
                if self.object_masks is not None:
                    mask = self.object_masks[row.render]  # [H, W] stored render pixels
                    w, h = (int(v) for v in self.renders.image_size[row.render])
                    on = points_on_mask(points, mask, (mask.shape[1] / w, mask.shape[0] / h))
                    row.object_inliers = int((inlier & on).sum())
            if self.localizer is not None and len(pairs):
                world, valid = self.localizer.lift(row.render, points, self.renders.image_size[row.render])
                correspondences.append((row.render, world[valid], goal.keypoints[pairs[valid, 0]] + 0.5))

    def localize_goal(self, episode: Episode, correspondences: list) -> Localization | None:
        """The goal camera localized from the re-scored pairs (None without a localizer or a pose)."""
        if self.localizer is None:
            return None
        k_goal, width = self.goal_intrinsics(episode.goal_index)
        return self.localizer.localize(self.goal_thumbnails[episode.goal_index], k_goal, width, correspondences,
                                       list(episode.candidates))

    def unsure(self, localization: Localization | None) -> bool:
        """Whether the localization leaves the selection in doubt (``rescore.escalate_below``): no
        pose, no candidate fitting the goal image (with the fit test on), or a chosen view whose
        colour agrees with the goal image less than ``escalate_below``."""
        if localization is None:
            return True
        if self.params.localize.checks_fit and not localization.fitting:
            return True
        return localization.agreement < self.params.rescore.escalate_below


def selection_of(rows: list[RenderRow], score: str, instance: int) -> Selection:
    """The selection of ``instance`` with its best Omega and the best Omega of the other instances
    (-1 where none was re-scored)."""
    omega: dict[int, int] = {}
    for row in rows:
        if row.rescored:
            omega[row.instance] = max(omega.get(row.instance, -1), row.omega(score))
    others = [v for i, v in omega.items() if i != instance]
    return Selection(instance, omega.get(instance, -1), max(others) if others else -1)


class RandomMatcher:
    name = "random"

    def __init__(self, seed: int, scene: str):
        self.seed = seed
        self.scene = scene

    def match(self, episode: Episode) -> EpisodeMatch:
        if not episode.candidates:
            return EpisodeMatch(Selection(NO_INSTANCE, -1, -1), [], NO_CANDIDATES, -1)
        rng = np.random.default_rng(stable_seed("random-matcher", self.seed, self.scene, episode.episode_id))
        choice = int(episode.candidates[int(rng.integers(len(episode.candidates)))])
        return EpisodeMatch(Selection(choice, -1, -1), [], OK, -1)


class OracleMatcher:
    """Evaluation only: the true instance, whatever the candidates are."""

    name = "oracle"

    def __init__(self, true_instance: dict[str, int]):
        self.true_instance = dict(true_instance)

    def match(self, episode: Episode) -> EpisodeMatch:
        if episode.goal_object_id not in self.true_instance:
            return EpisodeMatch(Selection(NO_INSTANCE, -1, -1), [], ORACLE_UNKNOWN_OBJECT, -1)
        instance = self.true_instance[episode.goal_object_id]
        if instance < 0:
            return EpisodeMatch(Selection(NO_INSTANCE, -1, -1), [], ORACLE_NO_INSTANCE, -1)
        return EpisodeMatch(Selection(instance, -1, -1), [], OK, -1)
