"""The grounding stage's core: match selections + instances + map -> one grounded goal per episode."""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..datasets.iin import Episode
from .ground import NO_GOAL, GroundedGoal, goal_error, ground_members, oracle_goal
from .params import GroundingParams
from .table import AXES

log = logging.getLogger("steps.grounding")

SELECTION_COLUMNS = ("episode_id", "predicted_category", "candidates", "selected_instance", "best_matches",
                     "second_matches", "seconds", "ranking")


def read_selections(path: Path | str) -> pd.DataFrame:
    """The match stage's per-episode selections (docs/matching.md), ``episode_id`` as strings."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: selections table does not exist")
    frame = pd.read_csv(path, dtype={"episode_id": str, "predicted_category": str, "ranking": str},
                        keep_default_na=False, na_values={"best_matches": [""], "second_matches": [""]})
    missing = [c for c in SELECTION_COLUMNS if c not in frame.columns]
    if missing:
        raise ValueError(f"{path}: columns {missing} are missing")
    return frame


def read_truth(path: Path | str) -> dict[int, int]:
    """Evaluation only: instance id -> dominant true object id (-1 none) from instances_truth.csv."""
    frame = pd.read_csv(path)
    for column in ("instance", "object_id"):
        if column not in frame.columns:
            raise ValueError(f"{path}: column {column!r} is missing")
    return {int(i): int(o) for i, o in zip(frame["instance"], frame["object_id"])}


def _goal_columns(goal: GroundedGoal) -> dict:
    out = {}
    for prefix, values in (("center", goal.center), ("box_min", goal.box_min), ("box_max", goal.box_max)):
        out.update({f"{prefix}_{a}": float(v) for a, v in zip(AXES, values)})
    out["members_kept"] = goal.members_kept
    return out


def ground_episodes(
    episodes: Sequence[Episode],
    selections: pd.DataFrame,
    members: Mapping[int, np.ndarray],  # instance id -> member centres [M, 3]
    categories: Mapping[int, str],  # instance id -> category
    params: GroundingParams,
    true_boxes: Mapping[int, tuple[np.ndarray, np.ndarray]] | None = None,  # object id -> (centre, size); evaluation / oracle
    truth: Mapping[int, int] | None = None,  # instance -> dominant object id; evaluation only
) -> list[dict]:
    """One goals-table row per episode (docs/grounding.md)."""
    by_episode = {str(r.episode_id): r for r in selections.itertuples(index=False)}
    cache: dict[int, GroundedGoal] = {}
    rows = []
    for episode in episodes:
        key = str(episode.episode_id)
        if key not in by_episode:
            raise ValueError(f"episode {key} of {episode.scene_name} has no row in the selections table")
        sel = by_episode[key]
        object_id = int(episode.goal_object_id)
        true_box = (true_boxes or {}).get(object_id)
        instance = int(sel.selected_instance)
        if params.source == "oracle_goal":
            if true_box is None:
                raise ValueError(f"oracle_goal: object {object_id} of episode {key} has no true box in the store")
            goal, source = oracle_goal(*true_box), "oracle_goal"
        elif instance >= 0:
            if instance not in members:
                raise ValueError(f"episode {key}: selected instance {instance} is not in the instances file")
            if instance not in cache:
                cache[instance] = ground_members(members[instance], params)
            goal, source = cache[instance], "match"
        else:
            goal, source = NO_GOAL, "none"
        true_instances = sorted(i for i, o in (truth or {}).items() if o == object_id)
        row = {
            "scene": episode.scene_name, "episode_id": key, "goal_source": source,
            "instance": instance if source == "match" else -1,
            "category": categories.get(instance, sel.predicted_category) if source == "match" else sel.predicted_category,
            **_goal_columns(goal),
            "predicted_category": sel.predicted_category, "candidates": int(sel.candidates),
            "best_matches": sel.best_matches, "second_matches": sel.second_matches, "match_seconds": sel.seconds,
            "true_object_id": str(episode.goal_object_id),
            "true_category": episode.object_category,
            "true_instances": ";".join(map(str, true_instances)),
            "correct": int(truth is not None and instance >= 0 and truth.get(instance, -1) == object_id),
            "goal_error_m": goal_error(goal, None if true_box is None else true_box[0]),
        }
        rows.append(row)
    done = [r for r in rows if r["goal_source"] != "none"]
    log.info("%d episodes grounded (%s), %d without a goal; %d correct instances; median goal error %.2f m",
             len(done), params.source, len(rows) - len(done), sum(r["correct"] for r in rows),
             float(np.nanmedian([r["goal_error_m"] for r in rows])) if rows and true_boxes else float("nan"))
    return rows


def parse_ranking(text: str, selected: int, where: str) -> list[int]:
    """A selections row's ``ranking`` (``;``-separated instance ids, i_max first)."""
    try:
        ranking = [int(t) for t in str(text).split(";") if t.strip()]
    except ValueError as error:
        raise ValueError(f"{where}: ranking {text!r} is not ';'-separated instance ids") from error
    if selected >= 0 and ranking[:1] != [selected]:
        raise ValueError(f"{where}: ranking {text!r} does not start with the selected instance {selected}")
    return ranking


def ground_candidates(
    episodes: Sequence[Episode],
    selections: pd.DataFrame,
    members: Mapping[int, np.ndarray],  # instance id -> member centres [M, 3]
    categories: Mapping[int, str],
    params: GroundingParams,
    true_boxes: Mapping[int, tuple[np.ndarray, np.ndarray]] | None = None,  # oracle_goal only
) -> list[dict]:
    """``goal_candidates.csv`` rows: per episode the first ``params.candidates`` instances of the match
    ranking, grounded as the goal is (rank 0 is goals.csv's goal); one oracle row with
    ``oracle_goal``; none for an episode without a goal."""
    by_episode = {str(r.episode_id): r for r in selections.itertuples(index=False)}
    cache: dict[int, GroundedGoal] = {}
    rows = []
    for episode in episodes:
        key = str(episode.episode_id)
        if key not in by_episode:
            raise ValueError(f"episode {key} of {episode.scene_name} has no row in the selections table")
        sel = by_episode[key]
        base = {"scene": episode.scene_name, "episode_id": key}
        if params.source == "oracle_goal":
            true_box = (true_boxes or {}).get(int(episode.goal_object_id))
            if true_box is None:
                raise ValueError(f"oracle_goal: object {episode.goal_object_id} of episode {key} has no true box")
            rows.append({**base, "rank": 0, "goal_source": "oracle_goal", "instance": -1,
                         "category": sel.predicted_category, **_goal_columns(oracle_goal(*true_box))})
            continue
        ranking = parse_ranking(sel.ranking, int(sel.selected_instance), f"selections row of episode {key}")
        for rank, instance in enumerate(ranking[: params.candidates]):
            if instance not in members:
                raise ValueError(f"episode {key}: ranked instance {instance} is not in the instances file")
            if instance not in cache:
                cache[instance] = ground_members(members[instance], params)
            rows.append({**base, "rank": rank, "goal_source": "match", "instance": instance,
                         "category": categories.get(instance, ""), **_goal_columns(cache[instance])})
    return rows
