"""Multi-floor scenes split into floors: the unit of exploration and mapping on a real dataset.

The public GaussNav code stores observations per scene floor, floors being more than 1.0 m apart
in height; IIN v3 episodes are single-floor (start and goals on one floor). A scene's episodes are
grouped by their start heights: sorted, a new floor begins where the next height is more than
``gap`` metres above the previous one. Each floor becomes a unit with its own content file (its
episodes and the goals they name), explored from its first episode and mapped on its own. Units are
named ``<SceneID>_f<k>`` (k = 0 for the lowest floor); a scene with one floor keeps its SceneID.

    python -m steps.datasets.floors --content DATA/<split>/content/<SceneID>.json.gz --unit <unit> \\
        --gap 1.0 --out results/episodes/<split>/content/<unit>.json.gz
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from .iin import DatasetFormatError, SceneEpisodes, read_scene_episodes, write_scene_episodes


def floor_labels(heights: np.ndarray, gap: float) -> np.ndarray:
    """Floor index (0 = lowest) of each start height ``heights`` [N] (metres), floors more than ``gap`` apart."""
    heights = np.asarray(heights, np.float64).reshape(-1)
    if heights.size == 0:
        return np.zeros(0, np.int64)
    order = np.argsort(heights, kind="stable")
    steps = np.diff(heights[order]) > gap
    labels = np.empty(heights.size, np.int64)
    labels[order] = np.concatenate([[0], np.cumsum(steps)])
    return labels


def unit_name(scene: str, floor: int, floors: int) -> str:
    return scene if floors == 1 else f"{scene}_f{floor}"


def split_floors(content: SceneEpisodes, scene: str, gap: float) -> dict[str, SceneEpisodes]:
    """``{unit: SceneEpisodes}``: the scene's episodes per floor, each with the goals its episodes name."""
    heights = np.array([e.start_position[1] for e in content.episodes], np.float64)
    labels = floor_labels(heights, gap)
    floors = int(labels.max()) + 1 if labels.size else 1
    out = {}
    for k in range(floors):
        episodes = [e for e, label in zip(content.episodes, labels) if label == k]
        keys = {e.goal_key for e in episodes}
        goals = {key: g for key, g in content.goals.items() if key in keys}
        out[unit_name(scene, k, floors)] = SceneEpisodes(goals, episodes)
    return out


def scene_of_unit(unit: str) -> str:
    """The SceneID of a unit name (``<SceneID>`` or ``<SceneID>_f<k>``)."""
    return unit.split("_f")[0]


def content_floors(content_path: Path, gap: float) -> dict[str, SceneEpisodes]:
    """:func:`split_floors` of one scene's content file ``<SceneID>.json.gz``."""
    path = Path(content_path)
    return split_floors(read_scene_episodes(path), path.name.split(".")[0], gap)


def scene_units(content_path: Path, gap: float) -> list[str]:
    """The unit names of one scene's content file (what the workflow plans)."""
    return list(content_floors(content_path, gap))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m steps.datasets.floors", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--content", type=Path, required=True, help="the scene's content/<SceneID>.json.gz")
    parser.add_argument("--unit", required=True, help="<SceneID> or <SceneID>_f<k>")
    parser.add_argument("--gap", type=float, required=True, help="metres between floors (dataset.floor_gap)")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    try:
        units = content_floors(args.content, args.gap)
        if args.unit not in units:
            raise ValueError(f"{args.content}: unit {args.unit!r} is not one of its floors {sorted(units)} "
                             f"(dataset.floor_gap {args.gap} m)")
        write_scene_episodes(args.out, units[args.unit])
    except (DatasetFormatError, ValueError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"{args.out}: {len(units[args.unit].episodes)} episodes, {len(units[args.unit].goals)} goals")
    return 0


if __name__ == "__main__":
    sys.exit(main())
