"""Episode metrics exactly as habitat-lab's navigation measures define them (habitat/tasks/nav/nav.py).

- ``distance_to_goal``: geodesic distance from the agent to the nearest goal view point
  (``DistanceToGoal`` with ``distance_to: VIEW_POINTS``); inf if unreachable.
- ``success``: 1 if STOP was called and ``distance_to_goal < success_distance`` then, else 0.
- ``spl``: ``success * d0 / max(d0, L)``, with ``d0`` the distance_to_goal at reset and ``L`` the
  summed Euclidean length of the agent's path (every step's displacement, collisions included).
- ``soft_spl``: ``max(0, 1 - d / d0) * d0 / max(d0, L)`` with ``d`` the final distance_to_goal
  (no STOP needed).
- ``num_steps``: the episode length, the number of actions taken (the final STOP included).
- ``collisions``: the number of steps whose action was blocked (``Collisions.count``).
Where habitat-lab would divide by zero (``d0 = 0``) we take ``d0 / max(d0, L) = 1`` when
``L = 0`` too (0 otherwise) and a soft success of 1 when ``d = 0`` (0 otherwise).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .interface import Action

METRIC_NAMES = ("distance_to_goal", "success", "spl", "soft_spl", "num_steps", "collisions")


@dataclass
class EpisodeMetrics:
    distance_to_goal: float  # metres, at the end of the episode
    success: float  # 0 or 1
    spl: float  # in [0, 1]
    soft_spl: float  # in [0, 1]
    num_steps: int  # actions taken, STOP included
    collisions: int  # blocked steps
    path_length: float  # metres, L: summed Euclidean displacement
    start_distance_to_goal: float  # metres, d0
    stop_called: bool

    def as_dict(self) -> dict:
        return asdict(self)


def path_ratio(d0: float, path_length: float) -> float:
    """``d0 / max(d0, L)``, 1 where both are 0."""
    denominator = max(d0, path_length)
    return 1.0 if denominator == 0 else d0 / denominator


def soft_success(d0: float, distance: float) -> float:
    """``max(0, 1 - d / d0)`` (1 where d0 = d = 0, 0 where only d0 = 0)."""
    if d0 == 0:
        return 1.0 if distance == 0 else 0.0
    return max(0.0, 1.0 - distance / d0)


class EpisodeMeasures:
    """Streaming measures, updated after every step as habitat-lab's ``Measurements`` are."""

    def __init__(self, success_distance: float):
        self.success_distance = success_distance  # metres

    def reset(self, position: np.ndarray, distance_to_goal: float) -> None:
        self._previous = np.asarray(position, np.float64).copy()
        self.start_distance = float(distance_to_goal)
        self.distance = float(distance_to_goal)
        self.path_length = 0.0
        self.num_steps = 0
        self.collisions = 0
        self.stop_called = False

    def update(self, action: Action | int | str, position: np.ndarray, distance_to_goal: float, collided: bool) -> None:
        position = np.asarray(position, np.float64)
        self.path_length += float(np.linalg.norm(position - self._previous))
        self._previous = position.copy()
        self.distance = float(distance_to_goal)
        self.num_steps += 1
        self.collisions += int(bool(collided))
        if Action.parse(action) == Action.STOP:
            self.stop_called = True

    @property
    def success(self) -> float:
        return 1.0 if self.stop_called and self.distance < self.success_distance else 0.0

    def result(self) -> EpisodeMetrics:
        ratio = path_ratio(self.start_distance, self.path_length)
        finite = math.isfinite(self.start_distance)
        return EpisodeMetrics(
            distance_to_goal=self.distance,
            success=self.success,
            spl=self.success * ratio if finite else 0.0,
            soft_spl=soft_success(self.start_distance, self.distance) * ratio if finite else 0.0,
            num_steps=self.num_steps,
            collisions=self.collisions,
            path_length=self.path_length,
            start_distance_to_goal=self.start_distance,
            stop_called=self.stop_called,
        )


def episode_metrics(
    positions: np.ndarray,  # [T + 1, 3], the pose at reset then after each action
    distances: np.ndarray,  # [T + 1], distance_to_goal at those poses
    actions: list,  # [T] actions taken
    collided: list[bool],  # [T]
    success_distance: float,  # metres
) -> EpisodeMetrics:
    """The metrics of a whole recorded trajectory (same arithmetic as :class:`EpisodeMeasures`)."""
    positions = np.asarray(positions, np.float64)
    if not (len(positions) == len(distances) == len(actions) + 1 == len(collided) + 1):
        raise ValueError("positions and distances need one entry more than actions and collided")
    measures = EpisodeMeasures(success_distance)
    measures.reset(positions[0], float(distances[0]))
    for t, action in enumerate(actions):
        measures.update(action, positions[t + 1], float(distances[t + 1]), bool(collided[t]))
    return measures.result()


def summarise(rows: list[dict]) -> dict[str, float]:
    """Means of the metric columns over episodes (what the paper's tables report)."""
    if not rows:
        return {name: float("nan") for name in METRIC_NAMES}
    return {name: float(np.mean([r[name] for r in rows])) for name in METRIC_NAMES}
