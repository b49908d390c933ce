"""Typed parameters of the grounding stage (the ``grounding:`` config section; defaults in the schema)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class GroundingParams:
    """The selected instance's Gaussians -> a 3D goal (centre and extent)."""

    source: str  # "match": the matcher's selected instance | "oracle_goal": the true object's box (ablation)
    eps: float  # metres, DBSCAN radius that cleans the selected instance's member centres
    min_samples: int  # DBSCAN core-point count
    trim_percent: float  # percent of the cleaned members cut from each end of every axis for the box
    candidates: int  # ranked instances grounded per episode into goal_candidates.csv (rank 0 = the goal)

    def __post_init__(self) -> None:
        if self.source not in ("match", "oracle_goal"):
            raise ValueError(f"grounding.source must be 'match' or 'oracle_goal', got {self.source!r}")
        if self.candidates < 1:
            raise ValueError(f"grounding.candidates must be at least 1, got {self.candidates}")
