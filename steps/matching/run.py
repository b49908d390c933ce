"""The matching stage's two steps: feature stores, then the per-scene match tables.

- :func:`extract_features`: renders.h5 or goal_images.h5 -> features.h5 (once per image).
- :func:`match_scene`: goal images x per-instance renders (and the map, for the goal-camera
  localization) -> matches.csv, selections.csv (and an optional summary JSON and figure). Feature
  extraction is amortised per scene and reported apart from the per-episode matching seconds.
"""

from __future__ import annotations

import contextlib
import json
import logging
import statistics
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from ..atomic import atomic_path
from ..device import resolve_device
from ..instances import read_instances
from ..mapping.checkpoint import load_checkpoint
from ..params import as_dict
from ..renders.render import MapTensors
from .feature_store import FeatureStore, read_features, write_features
from .features import extractor_params, make_extractor, resize_to_max_side
from .inputs import (
    GoalSet,
    MatchingInputError,
    image_stack,
    read_goal_set,
    read_goal_thumbnails,
    read_oracle_table,
    read_predictions,
    read_render_geometry,
    read_render_instances,
    read_render_object_masks,
)
from .localize import GoalLocalizer
from .matchers import (
    Episode,
    EpisodeMatch,
    FeatureMatcher,
    Matcher,
    OracleMatcher,
    RandomMatcher,
)
from .params import FeatureParams, MatchingParams
from .selection import candidate_instances

log = logging.getLogger("steps.matching")

MATCH_COLUMNS = ("scene", "episode_id", "goal_index", "instance", "render", "first_pass", "matches", "inliers",
                 "rescored", "object_inliers", "first_pass_inliers")
SELECTION_COLUMNS = ("scene", "episode_id", "goal_index", "goal_image_id", "predicted_category", "category",
                     "candidates", "candidate_instances", "candidate_renders", "rescored", "goal_keypoints",
                     "selected_instance", "best_matches", "second_matches", "seconds", "status", "ranking",
                     "selected_by", "pose_hypotheses", "pose_inliers", "pose_agreement", "goal_camera_x", "goal_camera_y",
                     "goal_camera_z", "selected_visibility", "selected_coverage", "fitting_candidates", "escalated")


# ----------------------------------------------------------------------------- features

def extract_features(images: Path, kind: str, extractor: str, params: FeatureParams, out: Path,
                     stage_config: dict | None = None, device: str = "cpu") -> dict:
    """Features of every image of ``images`` (kind ``renders`` or ``goals``) -> ``out``; returns a summary.
    ``device`` is ``matching.device``'s value (DISK runs there)."""
    max_side = params.render_max_side if kind == "renders" else params.goal_max_side
    model = make_extractor(extractor, params, resolve_device(device, "matching.device"))
    features, sizes, seconds = [], [], []
    with image_stack(images, kind) as stack:
        for index in tqdm(range(len(stack)), desc=f"{extractor} features of {kind}", unit="image"):
            rgb = stack[index]  # uint8 [H, W, 3]
            start = time.perf_counter()
            result = model(resize_to_max_side(rgb, max_side))
            seconds.append(time.perf_counter() - start)
            features.append(result)
            sizes.append((int(rgb.shape[1]), int(rgb.shape[0])))
    attrs = {"kind": kind, "extractor": extractor, "extractor_params": as_dict(extractor_params(extractor, params)),
             "max_side": max_side, "source": str(images), "config": stage_config or {}}
    write_features(out, features, sizes, seconds, attrs, params.descriptor_dtype, model.descriptor_dim)
    summary = {"images": len(features), "keypoints_mean": float(np.mean([len(f) for f in features])) if features else 0.0,
               "seconds_total": float(np.sum(seconds)), "seconds_per_image": float(np.mean(seconds)) if seconds else 0.0}
    log.info("%s: %d images (%s), %.0f keypoints each, %.2f s per image", out, summary["images"], kind,
             summary["keypoints_mean"], summary["seconds_per_image"])
    return summary


# ----------------------------------------------------------------------------- match tables

@dataclass
class MatchInputs:
    goal_images: Path  # goal_images.h5 (goal table and episodes; images only for the figure)
    instances: Path  # instances.h5 (instance id -> category)
    renders: Path | None = None  # renders.h5 (render -> instance); needed by the feature matchers
    goal_features: Path | None = None
    render_features: Path | None = None
    predictions: Path | None = None  # goal_predictions.csv; None = classifier off (all instances)
    oracle_table: Path | None = None  # evaluation only, for the oracle matcher
    gaussians: Path | None = None  # gaussians.pt (the map); needed by matching.localize


@dataclass
class MatchOutputs:
    matches: Path
    selections: Path
    summary: Path | None = None
    figure: Path | None = None


@dataclass
class EpisodeResult:
    episode: Episode
    goal_image_id: int
    predicted_category: str
    match: EpisodeMatch
    seconds: float


def _check_store(store: FeatureStore, kind: str, extractor: str, count: int, images_path: Path) -> None:
    if store.attrs.get("kind") != kind:
        raise MatchingInputError(f"{store.path}: holds features of {store.attrs.get('kind')!r}, expected {kind!r}")
    if store.extractor != extractor:
        raise MatchingInputError(f"{store.path}: features from extractor {store.extractor!r}; this matcher needs "
                                 f"{extractor!r}")
    if len(store) != count:
        raise MatchingInputError(f"{store.path}: features of {len(store)} images, but {images_path} has {count}")


def _episodes(goals: GoalSet, predictions: dict | None, categories: dict[int, str], fallback: str,
              path: Path | None, top_categories: int = 1) -> list[tuple[Episode, str]]:
    out = []
    for episode_id, goal_index in zip(goals.episode_id, goals.goal_index.tolist()):
        prediction = None
        if predictions is not None:
            if goal_index not in predictions:
                raise MatchingInputError(f"{path}: no prediction for goal_index {goal_index} (episode {episode_id})")
            prediction = predictions[goal_index]
        category, candidates, _ = candidate_instances(prediction, categories, fallback, top_categories)
        prior = () if prediction is None else tuple(float(prediction.probabilities.get(categories[i], 0.0))
                                                     for i in candidates)
        out.append((Episode(episode_id, int(goal_index), goals.goal_object_id[goal_index], category, tuple(candidates),
                            prior),
                    "" if prediction is None else prediction.category))
    return out


def build_matcher(params: MatchingParams, inputs: MatchInputs, goals: GoalSet, scene: str, seed: int,
                  categories: dict[int, str], members: dict[int, np.ndarray] | None = None) -> Matcher:
    """The configured matcher; ``members`` (instance -> Gaussian indices) are needed by ``localize``."""
    if params.extractor is None and inputs.gaussians is not None:
        raise MatchingInputError(f"{inputs.gaussians}: the map is read by the feature matchers' localization only "
                                 f"(matcher {params.matcher!r})")
    if params.matcher == "oracle":
        if inputs.oracle_table is None:
            raise MatchingInputError("the oracle matcher needs --oracle-table (goal_object_id -> true instance)")
        return OracleMatcher(read_oracle_table(inputs.oracle_table, scene))
    if inputs.oracle_table is not None:
        raise MatchingInputError(f"{inputs.oracle_table}: the oracle table is read by the oracle matcher only "
                                 f"(matcher {params.matcher!r})")
    if params.matcher == "random":
        return RandomMatcher(seed, scene)
    for name in ("renders", "goal_features", "render_features"):
        if getattr(inputs, name) is None:
            raise MatchingInputError(f"matcher {params.matcher!r} needs --{name.replace('_', '-')}")
    render_instances = read_render_instances(inputs.renders)
    unknown = sorted(set(render_instances.tolist()) - set(categories))
    if unknown:
        raise MatchingInputError(f"{inputs.renders}: renders of instances {unknown[:5]} that {inputs.instances} "
                                 "does not have")
    goal_store = read_features(inputs.goal_features)
    render_store = read_features(inputs.render_features)
    _check_store(goal_store, "goals", params.extractor, goals.image_count, inputs.goal_images)
    _check_store(render_store, "renders", params.extractor, int(render_instances.shape[0]), inputs.renders)
    if goal_store.attrs.get("extractor_params") != render_store.attrs.get("extractor_params"):
        log.warning("goal and render features were extracted with different parameters: %s vs %s",
                    goal_store.attrs.get("extractor_params"), render_store.attrs.get("extractor_params"))
    masks = read_render_object_masks(inputs.renders, params.object_mask_dilate) if params.score == "object_inliers" else None
    if not params.localize.enabled:
        if inputs.gaussians is not None:
            raise MatchingInputError(f"{inputs.gaussians}: the map is read by matching.localize only (it is off)")
        return FeatureMatcher(params, goal_store, render_store, render_instances, seed, masks)
    if inputs.gaussians is None:
        raise MatchingInputError("matching.localize.enabled needs --gaussians (the scene's gaussians.pt); set "
                                 "matching.localize.enabled false to select by matches alone")
    if members is None:
        raise ValueError("matching.localize needs the instances' members (build_matcher(..., members=...))")
    localizer = build_localizer(params, inputs, members, seed)
    return FeatureMatcher(params, goal_store, render_store, render_instances, seed, masks, localizer,
                          read_goal_thumbnails(inputs.goal_images, params.localize.resolution), goals.hfov)


def build_localizer(params: MatchingParams, inputs: MatchInputs, members: dict[int, np.ndarray],
                    seed: int) -> GoalLocalizer:
    """The goal localizer of one scene: the map's Gaussians, the instances' members, the renders' depth."""
    device = resolve_device(params.device, "matching.device")
    try:
        gaussians = load_checkpoint(inputs.gaussians, device)
    except (OSError, KeyError, RuntimeError, ValueError) as error:
        raise MatchingInputError(f"{inputs.gaussians}: cannot read the map checkpoint: {error}") from error
    tensors = MapTensors.from_gaussians(gaussians, device)
    largest = max((int(m.max()) for m in members.values() if len(m)), default=-1)
    if largest >= len(tensors):
        raise MatchingInputError(f"{inputs.instances}: member index {largest} but {inputs.gaussians} holds "
                                 f"{len(tensors)} Gaussians (instances of another map?)")
    depth, c2w, k = read_render_geometry(inputs.renders)
    return GoalLocalizer(params.localize, tensors, members, depth, c2w, k, seed)


def match_episodes(matcher: Matcher, episodes: list[tuple[Episode, str]], goals: GoalSet) -> list[EpisodeResult]:
    results = []
    for episode, predicted in tqdm(episodes, desc=f"{matcher.name} matching", unit="episode"):
        start = time.perf_counter()
        match = matcher.match(episode)
        seconds = time.perf_counter() - start
        results.append(EpisodeResult(episode, int(goals.goal_image_id[episode.goal_index]), predicted, match, seconds))
    return results


def match_table(scene: str, results: list[EpisodeResult]) -> pd.DataFrame:
    rows = [(scene, r.episode.episode_id, r.episode.goal_index, row.instance, row.render, row.first_pass, row.matches,
             row.inliers, int(row.rescored), row.object_inliers, row.first_pass_inliers)
            for r in results for row in r.match.rows]
    return pd.DataFrame(rows, columns=list(MATCH_COLUMNS))


def selection_table(scene: str, results: list[EpisodeResult]) -> pd.DataFrame:
    rows = []
    for r in results:
        e, m, loc = r.episode, r.match, r.match.localization
        pose = (loc.hypotheses, loc.pose.inliers, round(loc.agreement, 6), *np.round(loc.pose.position, 6).tolist(),
                round(loc.visibility.get(m.selection.instance, 0.0), 4),
                round(loc.coverage[m.selection.instance], 4) if m.selection.instance in loc.coverage else np.nan,
                ";".join(str(i) for i in loc.fitting)) if loc is not None \
            else (0, 0, np.nan, np.nan, np.nan, np.nan, np.nan, np.nan, "")
        rows.append((scene, e.episode_id, e.goal_index, r.goal_image_id, r.predicted_category, e.category,
                     len(e.candidates), ";".join(str(i) for i in e.candidates), len(m.rows),
                     sum(row.rescored for row in m.rows), m.goal_keypoints, m.selection.instance, m.selection.best,
                     m.selection.second, round(r.seconds, 6), m.status, ";".join(str(i) for i in m.ranked()),
                     m.selected_by, *pose, int(m.escalated)))
    return pd.DataFrame(rows, columns=list(SELECTION_COLUMNS))


def match_scene(inputs: MatchInputs, params: MatchingParams, outputs: MatchOutputs, seed: int,
                stage_config: dict | None = None) -> dict:
    """The match tables of one scene; returns the summary (also written to ``outputs.summary``)."""
    instance_set = read_instances(inputs.instances)
    scene = str(instance_set.attrs.get("scene", ""))
    categories = {inst.id: inst.category for inst in instance_set.instances}
    goals = read_goal_set(inputs.goal_images)
    if goals.scene is not None and scene and goals.scene != scene:
        raise MatchingInputError(f"{inputs.goal_images}: scene {goals.scene!r}, but {inputs.instances} is {scene!r}")
    if params.use_classifier and inputs.predictions is None:
        raise MatchingInputError("matching.use_classifier is true but no --predictions (goal_predictions.csv) was "
                                 "given; set use_classifier false to make every instance a candidate")
    if not params.use_classifier and inputs.predictions is not None:
        raise MatchingInputError(f"{inputs.predictions}: matching.use_classifier is false, so no predictions are read")
    predictions = read_predictions(inputs.predictions, scene or goals.scene) if inputs.predictions else None
    episodes = _episodes(goals, predictions, categories, params.candidate_fallback, inputs.predictions,
                         params.top_categories)
    members = {inst.id: inst.members for inst in instance_set.instances}
    matcher = build_matcher(params, inputs, goals, scene, seed, categories, members)
    start = time.perf_counter()
    if isinstance(matcher, FeatureMatcher):
        matcher.prepare()
    setup_seconds = time.perf_counter() - start
    results = match_episodes(matcher, episodes, goals)
    matches, selections = match_table(scene, results), selection_table(scene, results)
    summary = scene_summary(scene, params, matcher, results, setup_seconds, stage_config)
    with contextlib.ExitStack() as stack:
        tmp_matches = stack.enter_context(atomic_path(outputs.matches))
        tmp_selections = stack.enter_context(atomic_path(outputs.selections))
        matches.to_csv(tmp_matches, index=False)
        selections.to_csv(tmp_selections, index=False)
        if outputs.figure is not None:
            from .figure import match_figure

            tmp_figure = stack.enter_context(atomic_path(outputs.figure))
            match_figure(tmp_figure, inputs, matcher, results)
        if outputs.summary is not None:
            tmp_summary = stack.enter_context(atomic_path(outputs.summary))
            tmp_summary.write_text(json.dumps(summary, indent=1))
    log.info("%s: %d episodes, matcher %s, median %.2f s per episode (features apart), statuses %s", scene,
             len(results), params.matcher, summary["seconds_median"], summary["status_counts"])
    return summary


def scene_summary(scene: str, params: MatchingParams, matcher: Matcher, results: list[EpisodeResult],
                  setup_seconds: float, stage_config: dict | None) -> dict:
    seconds = [r.seconds for r in results]
    statuses: dict[str, int] = {}
    for r in results:
        statuses[r.match.status] = statuses.get(r.match.status, 0) + 1
    summary = {"scene": scene, "matcher": params.matcher, "episodes": len(results),
               "seconds_median": statistics.median(seconds) if seconds else 0.0,
               "seconds_mean": float(np.mean(seconds)) if seconds else 0.0,
               "seconds_max": max(seconds) if seconds else 0.0,
               "setup_seconds": setup_seconds,
               "first_pass_pairs": sum(len(r.match.rows) for r in results),
               "rescored_pairs": sum(row.rescored for r in results for row in r.match.rows),
               "escalated_episodes": sum(r.match.escalated for r in results),
               "status_counts": statuses, "params": as_dict(params), "config": stage_config or {}}
    if isinstance(matcher, FeatureMatcher):
        for name, store in (("goal", matcher.goals), ("render", matcher.renders)):
            summary[f"{name}_features"] = {"images": len(store), "seconds_total": float(np.sum(store.seconds)),
                                           "seconds_per_image": float(np.mean(store.seconds)) if len(store) else 0.0,
                                           "keypoints_mean": float(np.mean(np.diff(store.offsets))) if len(store) else 0.0}
    return summary
