"""``goals.csv``: one grounded goal per episode (what the navigation agent reads) plus evaluation columns.

Columns (docs/grounding.md):

- method: ``scene``, ``episode_id``, ``goal_source`` (``match`` | ``oracle_goal`` | ``none``: no
  candidate, no goal), ``instance`` (selected instance id, -1 none), ``category`` (the instance's or,
  with no instance, the predicted one), ``center_{x,y,z}``, ``box_min_{x,y,z}``, ``box_max_{x,y,z}``
  (metres, habitat world frame; NaN with no goal), ``members_kept``; copied from the match table:
  ``predicted_category``, ``candidates``, ``best_matches``, ``second_matches``, ``match_seconds``.
- evaluation only (never read by the agent): ``true_object_id`` (the episode's goal_object_id),
  ``true_category`` (its object_category),
  ``true_instances`` (instances whose dominant true object it is, ``;``-separated), ``correct``
  (1 when the selected instance's dominant object is the goal object), ``goal_error_m`` (metres from
  the grounded centre to the true box centre).

``goal_candidates.csv`` (:func:`write_candidates`): per episode the first ``grounding.candidates``
instances of the match ranking, grounded alike (``rank`` 0 = the goal above), for a verifying agent.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..atomic import atomic_path

AXES = ("x", "y", "z")
GOAL_COLUMNS = ("scene", "episode_id", "goal_source", "instance", "category",
                *(f"center_{a}" for a in AXES), *(f"box_min_{a}" for a in AXES), *(f"box_max_{a}" for a in AXES),
                "members_kept", "predicted_category", "candidates", "best_matches", "second_matches", "match_seconds")
EVALUATION_COLUMNS = ("true_object_id", "true_category", "true_instances", "correct", "goal_error_m")
COLUMNS = GOAL_COLUMNS + EVALUATION_COLUMNS


CANDIDATE_COLUMNS = ("scene", "episode_id", "rank", "goal_source", "instance", "category",
                     *(f"center_{a}" for a in AXES), *(f"box_min_{a}" for a in AXES), *(f"box_max_{a}" for a in AXES),
                     "members_kept")


def write_candidates(path: Path | str, rows: list[dict]) -> None:
    """``goal_candidates.csv`` (:data:`CANDIDATE_COLUMNS`): per episode its ranked, grounded instances."""
    frame = pd.DataFrame(rows, columns=list(CANDIDATE_COLUMNS))
    with atomic_path(path) as tmp:
        frame.to_csv(tmp, index=False, float_format="%.6g")


class GoalsTableError(ValueError):
    """A goals table that is missing or lacks columns; names the file."""


def write_goals(path: Path | str, rows: list[dict]) -> None:
    frame = pd.DataFrame(rows, columns=list(COLUMNS))
    with atomic_path(path) as tmp:
        frame.to_csv(tmp, index=False, float_format="%.6g")


def read_goals(path: Path | str, evaluation: bool = False) -> pd.DataFrame:
    """The goals table, ``episode_id`` as strings; only the method's columns unless ``evaluation``."""
    path = Path(path)
    if not path.is_file():
        raise GoalsTableError(f"{path}: goals table does not exist")
    frame = pd.read_csv(path, dtype={"scene": str, "episode_id": str, "goal_source": str, "true_object_id": str,
                                     "true_instances": str, "true_category": str})
    wanted = COLUMNS if evaluation else GOAL_COLUMNS
    missing = [c for c in wanted if c not in frame.columns]
    if missing:
        raise GoalsTableError(f"{path}: columns {missing} are missing")
    return frame[list(wanted)]


def goal_arrays(row) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(centre, box_min, box_max), float64 [3] each, of one goals-table row."""
    return tuple(np.array([row[f"{p}_{a}"] for a in AXES], np.float64) for p in ("center", "box_min", "box_max"))
