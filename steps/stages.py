"""The stage graph: which config keys each stage's jobs read, and which stages feed it.

Every rule of the workflow is one stage here (rule name = stage name; logs and benchmarks live
under ``logs/<stage>/`` and ``benchmarks/<stage>/``). A stage declares

- ``reads``: the config keys its jobs read, as dotted paths (``"world.scene"`` is the ``scene``
  mapping inside ``world``). A job receives exactly these keys (:func:`job_config`) as a rule
  param, so Snakemake reruns it when one of them changes and for nothing else. Scene- and
  split-specific values (a scene's index, its split's episode count) are separate params.
- ``upstream``: the stages whose artifacts it consumes. Their changes reach it through its input
  files; the graph is used to place a variant's artifacts.
- ``shared``: stages whose artifacts every variant shares (the world, the exploration record); a
  variant may not change the keys they read (the schema's ``variants`` entry forbids them).

A variant's artifact of a stage lives under the variant's name when the variant changes a key read
by the stage or by any stage upstream of it, and under ``default`` otherwise
(:func:`stage_variant`), so a variant recomputes exactly the stages it changes and reuses the rest.
"""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from typing import Any

from .config import BASE_VARIANT, ConfigError, variant_config


@dataclass(frozen=True)
class Stage:
    name: str
    reads: tuple[str, ...]  # dotted config paths the stage's jobs read
    upstream: tuple[str, ...] = ()  # stages whose artifacts it consumes
    shared: bool = False  # artifacts shared by every variant (variants may not change its keys)


STAGES: dict[str, Stage] = {s.name: s for s in (
    Stage("world_scene", ("seed", "agent", "world.scene_dataset", "world.scene", "world.navgrid"), shared=True),
    Stage("world_episodes", ("seed", "agent", "world.scene_dataset", "world.episodes"), ("world_scene",), shared=True),
    Stage("world_index", (), ("world_episodes",), shared=True),
    Stage("world_dataset_config", (), shared=True),
    Stage("world_stats", (), ("world_index",), shared=True),
    Stage("floor_episodes", ("dataset.floor_gap",), shared=True),
    Stage("episodes_index", (), ("floor_episodes",), shared=True),
    Stage("explore", ("agent", "simulator", "explore"), ("world_episodes",), shared=True),
    Stage("explore_coverage", ("simulator.sensor",), ("explore",), shared=True),
    Stage("mapping", ("seed", "mapping"), ("explore",)),
    Stage("instances", ("instances",), ("mapping",)),
    Stage("goal_images", ("agent", "simulator"), ("world_episodes",), shared=True),
    Stage("classifier_views", ("seed", "agent", "world.scene_dataset", "world.episodes", "classifier.data"), ("world_scene",)),
    Stage("train_classifier", ("seed", "classifier.model", "classifier.train", "classifier.augment", "classifier.data"),
          ("classifier_views",)),
    Stage("classify_goals", ("classifier.train.device", "classifier.predict"), ("train_classifier", "goal_images")),
    Stage("classifier_report", (), ("classify_goals",)),
    Stage("render_instances", ("agent", "simulator", "renders"), ("instances",)),
    Stage("render_features", ("matching.matcher", "matching.features", "matching.device"), ("render_instances",)),
    Stage("goal_features", ("matching.matcher", "matching.features", "matching.device"), ("goal_images",)),
    Stage("match_goals", ("seed", "matching"), ("render_features", "goal_features", "classify_goals", "instances")),
    Stage("ground_goals", ("grounding",), ("match_goals", "instances")),
    Stage("navmap", ("agent", "navmap"), ("mapping",)),
    Stage("navigate", ("seed", "agent", "simulator", "navigation", "matching"), ("ground_goals", "navmap", "goal_images")),
    Stage("metrics", (), ("navigate",)),
    Stage("scene_quality", (), ("explore_coverage", "mapping")),
)}


def stage(name: str) -> Stage:
    if name not in STAGES:
        raise KeyError(f"unknown stage '{name}'; stages are {sorted(STAGES)}")
    return STAGES[name]


def upstream_closure(name: str) -> tuple[str, ...]:
    """``name`` and every stage upstream of it, each once, upstream first."""
    order: list[str] = []

    def visit(n: str) -> None:
        for u in stage(n).upstream:
            visit(u)
        if n not in order:
            order.append(n)

    visit(name)
    return tuple(order)


def _get(config: dict, path: str) -> Any:
    node: Any = config
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            raise ConfigError(f"config key '{path}' is missing (read by a stage; is the config validated?)")
        node = node[part]
    return node


def subset(config: dict, paths: tuple[str, ...]) -> dict:
    """The nested mapping holding only the keys at ``paths`` of ``config``."""
    out: dict = {}
    for path in paths:
        parts = path.split(".")
        node = out
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = copy.deepcopy(_get(config, path))
    return out


def job_config(config: dict, name: str, variant: str = BASE_VARIANT) -> dict:
    """The keys a job of stage ``name`` reads, from the variant's effective config."""
    return subset(variant_config(config, variant), stage(name).reads)


def job_config_json(config: dict, name: str, variant: str = BASE_VARIANT) -> str:
    """Canonical JSON of :func:`job_config`: the ``--config-json`` a rule passes its command line."""
    return json.dumps(job_config(config, name, variant), sort_keys=True, separators=(",", ":"))


def stage_variant(config: dict, variant: str, name: str) -> str:
    """Where a variant's artifact of stage ``name`` lives: the variant's name, or ``default``."""
    if variant == BASE_VARIANT:
        return BASE_VARIANT
    for n in upstream_closure(name):
        if job_config(config, n, variant) != job_config(config, n, BASE_VARIANT):
            return variant
    return BASE_VARIANT


def variants(config: dict) -> list[str]:
    """``default`` and every configured variant."""
    return [BASE_VARIANT, *sorted(config.get("variants", {}) or {})]
