"""World statistics: how hard an IIN episode dataset makes picking the right instance.

One row per dataset (a split of episodes in habitat's layout, read with the one reader,
:mod:`steps.datasets.iin`), so that our synthetic splits and the real IIN v3 ``val_mini`` fixture
are measured by the same code. Everything in :func:`episode_stats` comes from the episode files
alone (which list only goal objects: for real data the distractor counts are lower bounds);
:func:`scene_file_stats` adds what only our scene files know (all annotated objects, exact copies).

    python -m steps.world stats --row "real val_mini=../shared/fixtures/iin_hm3d_v3_val_mini:val_mini" \\
        --row "our val=results/world/episodes:val:results/world/scene_datasets/synthetic_v1" \\
        --csv results/world/tables/world_stats.csv --markdown results/world/tables/world_stats.md
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..atomic import write_text
from ..datasets.iin import GOAL_CATEGORIES, SceneEpisodes, read_split

# The targets for a world as hard as HM3D (checked on every row; the real data passes them).
TARGETS = {
    "distractors_per_episode_mean": (">=", 3.5),
    "single_instance_episode_share": ("<=", 0.10),
    "goals_per_scene_min": (">=", 15),
    "image_goals_per_goal_median": (">=", 8),
    "object_coverage_median": ("in", (0.7, 0.9)),
    "scenes_missing_a_category": ("==", 0),
}


@dataclass(frozen=True)
class DatasetSpec:
    """One row: a label, the episodes root and split, and (for our worlds) the scene files' root."""

    label: str
    episodes_root: Path  # holds <split>/<split>.json.gz and <split>/content/
    split: str
    scenes_root: Path | None  # holds <split>/<SceneID>/<SceneID>.scene.json and .glb (ours only)

    @classmethod
    def parse(cls, text: str) -> "DatasetSpec":
        """``LABEL=EPISODES_ROOT:SPLIT[:SCENES_ROOT]``."""
        label, sep, rest = text.partition("=")
        parts = rest.split(":")
        if not sep or not label or len(parts) not in (2, 3) or not all(parts):
            raise ValueError(f"--row {text!r}: expected LABEL=EPISODES_ROOT:SPLIT[:SCENES_ROOT]")
        return cls(label, Path(parts[0]), parts[1], Path(parts[2]) if len(parts) == 3 else None)


def _floor_height(goal) -> float:
    """World y of the floor under a goal: the median height of its view points (agent positions)."""
    return float(np.median([v.position[1] for v in goal.view_points])) if goal.view_points else math.nan


def episode_stats(scenes: dict[str, SceneEpisodes]) -> dict:
    """The statistics that the episode files alone give (the same for real and synthetic data)."""
    goals_per_category = {name: {} for name in scenes}  # scene -> category -> goals
    for name, content in scenes.items():
        for goal in content.goals.values():
            goals_per_category[name][goal.object_category] = goals_per_category[name].get(goal.object_category, 0) + 1
    distractors, single = [], 0
    for name, content in scenes.items():
        for episode in content.episodes:
            n = goals_per_category[name].get(episode.object_category, 0)
            distractors.append(n - 1)
            single += n == 1
    goals = [g for c in scenes.values() for g in c.goals.values()]
    image_goals = [ig for g in goals for ig in g.image_goals]
    horizontal, distance, height = [], [], []
    for g in goals:
        centre, floor = np.asarray(g.position), _floor_height(g)
        for ig in g.image_goals:
            offset = np.asarray(ig.position) - centre
            horizontal.append(float(np.hypot(offset[0], offset[2])))
            distance.append(float(np.linalg.norm(offset)))
            height.append(ig.position[1] - floor)
    chairs = [goals_per_category[n].get("chair", 0) for n in scenes]
    per_scene_goals = [len(c.goals) for c in scenes.values()]
    missing = sorted(n for n in scenes if any(goals_per_category[n].get(c, 0) == 0 for c in GOAL_CATEGORIES))
    episodes = len(distractors)
    coverage = [ig.object_coverage for ig in image_goals]
    return {
        "scenes": len(scenes),
        "episodes": episodes,
        "goals": len(goals),
        "distractors_per_episode_mean": float(np.mean(distractors)) if distractors else math.nan,
        "single_instance_episodes": single,
        "single_instance_episode_share": single / episodes if episodes else math.nan,
        "chairs_per_scene": " ".join(str(c) for c in chairs),
        "goals_per_scene": " ".join(str(c) for c in per_scene_goals),
        "goals_per_scene_min": min(per_scene_goals) if per_scene_goals else 0,
        "image_goals_per_goal_median": float(np.median([len(g.image_goals) for g in goals])) if goals else math.nan,
        "image_goals_per_goal_max": max((len(g.image_goals) for g in goals), default=0),
        "object_coverage_median": float(np.median(coverage)) if coverage else math.nan,
        "object_coverage_p10": float(np.percentile(coverage, 10)) if coverage else math.nan,
        "object_coverage_p90": float(np.percentile(coverage, 90)) if coverage else math.nan,
        "object_coverage_above_0.95": float(np.mean(np.asarray(coverage) > 0.95)) if coverage else math.nan,
        "camera_floor_distance_min": min(horizontal, default=math.nan),
        "camera_floor_distance_median": float(np.median(horizontal)) if horizontal else math.nan,
        "camera_floor_distance_max": max(horizontal, default=math.nan),
        "camera_distance_3d_median": float(np.median(distance)) if distance else math.nan,
        "camera_height_min": float(np.nanmin(height)) if height else math.nan,
        "camera_height_max": float(np.nanmax(height)) if height else math.nan,
        "scenes_missing_a_category": len(missing),
        "scenes_missing_which": " ".join(missing),
    }


def copy_groups(glb_path: Path, categories: tuple[str, ...] = GOAL_CATEGORIES) -> list[list[int]]:
    """Object ids of the scene's exact copies among ``categories``: groups (of two or more) whose
    objects have the same category, byte-identical decoded textures and, part by part, the same
    triangles up to a placement (yaw about +y and a shift: triangle count, material, area and the
    spread of the vertices about their centroid, horizontally and vertically)."""
    from .glb import read_glb

    groups: dict[str, list[int]] = {}
    for obj in read_glb(glb_path):
        if obj.category not in categories:
            continue
        digest = hashlib.sha1(obj.category.encode())
        for prim in obj.primitives:
            centred = prim.positions.astype(np.float64) - prim.positions.mean(axis=0)  # [V, 3]
            tri = prim.positions[prim.indices.astype(np.int64)].astype(np.float64)  # [F, 3, 3]
            area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
            signature = [prim.triangle_count, prim.material, round(float(area), 4),
                         round(float((centred[:, [0, 2]] ** 2).sum()), 3), round(float((centred[:, 1] ** 2).sum()), 3)]
            digest.update(repr(signature).encode())
        for image in obj.textures:
            digest.update(hashlib.sha1(np.ascontiguousarray(image).tobytes()).digest())
        groups.setdefault(digest.hexdigest(), []).append(obj.object_id)
    return [ids for ids in groups.values() if len(ids) > 1]


def scene_file_stats(scenes: dict[str, SceneEpisodes], scenes_root: Path, split: str) -> dict:
    """What our scene files add: all annotated objects and instances (not only goals), exact copies."""
    objects, distractors, copies, goal_instances = [], [], [], []
    for name, content in scenes.items():
        path = scenes_root / split / name / f"{name}.scene.json"
        try:
            metadata = json.loads(path.read_text())
        except FileNotFoundError as error:
            raise FileNotFoundError(f"scene file {path} (for the episodes of {name}) does not exist") from error
        per_category: dict[str, int] = {}
        for o in metadata["objects"]:
            per_category[o["category"]] = per_category.get(o["category"], 0) + 1
        objects.append(len(metadata["objects"]))
        goal_instances.append(sum(per_category.get(c, 0) for c in GOAL_CATEGORIES))
        distractors += [per_category.get(e.object_category, 0) - 1 for e in content.episodes]
        groups = copy_groups(scenes_root / split / name / f"{name}.glb")
        copies.append(sum(len(g) for g in groups))
    return {
        "annotated_objects_per_scene": " ".join(str(n) for n in objects),
        "goal_category_instances_per_scene": " ".join(str(n) for n in goal_instances),
        "instances_besides_goal_per_episode_mean": float(np.mean(distractors)) if distractors else math.nan,
        "goal_objects_in_copy_groups_per_scene": " ".join(str(n) for n in copies),
    }


def dataset_row(spec: DatasetSpec) -> dict:
    scenes = read_split(spec.episodes_root, spec.split)
    if not scenes:
        raise ValueError(f"{spec.episodes_root / spec.split / 'content'}: no scene content files")
    row = {"dataset": spec.label, **episode_stats(scenes)}
    if spec.scenes_root is not None:
        row.update(scene_file_stats(scenes, spec.scenes_root, spec.split))
    return row


def meets(value, rule) -> bool | None:
    op, bound = rule
    if isinstance(value, float) and math.isnan(value):
        return None
    if op == ">=":
        return value >= bound
    if op == "<=":
        return value <= bound
    if op == "==":
        return value == bound
    return bound[0] <= value <= bound[1]


# Markdown rows: (label, how to show a row's values); the table first.
def _fmt(value, digits: int = 2) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


MARKDOWN_ROWS = (
    ("scenes / episodes / goals", lambda r: f"{r['scenes']} / {r['episodes']} / {r['goals']}"),
    ("same-category goals besides the goal, per episode (mean)", lambda r: _fmt(r["distractors_per_episode_mean"])),
    ("same-category instances besides the goal, per episode (mean, all annotated)",
     lambda r: _fmt(r.get("instances_besides_goal_per_episode_mean"))),
    ("episodes whose category has one goal in the scene",
     lambda r: f"{r['single_instance_episodes']} / {r['episodes']} ({_fmt(100 * r['single_instance_episode_share'], 0)}%)"),
    ("chair goals per scene", lambda r: r["chairs_per_scene"]),
    ("goals per scene", lambda r: r["goals_per_scene"]),
    ("image goals per goal (median, max)", lambda r: f"{_fmt(r['image_goals_per_goal_median'], 1)}, {r['image_goals_per_goal_max']}"),
    ("goal-image object_coverage (median; p10-p90; share > 0.95)",
     lambda r: f"{_fmt(r['object_coverage_median'])}; {_fmt(r['object_coverage_p10'])}-{_fmt(r['object_coverage_p90'])}; "
               f"{_fmt(r['object_coverage_above_0.95'])}"),
    ("goal-camera distance in the floor plane (min-median-max, m)",
     lambda r: f"{_fmt(r['camera_floor_distance_min'])}-{_fmt(r['camera_floor_distance_median'])}-{_fmt(r['camera_floor_distance_max'])}"),
    ("goal-camera distance in 3D (median, m)", lambda r: _fmt(r["camera_distance_3d_median"])),
    ("goal-camera height above the floor (m)", lambda r: f"{_fmt(r['camera_height_min'])}-{_fmt(r['camera_height_max'])}"),
    ("scenes missing a goal category", lambda r: r["scenes_missing_which"] or "none"),
    ("annotated objects per scene", lambda r: r.get("annotated_objects_per_scene") or "n/a"),
    ("goal-category instances per scene (all annotated)", lambda r: r.get("goal_category_instances_per_scene") or "n/a"),
    ("goal-category objects that are exact copies, per scene", lambda r: r.get("goal_objects_in_copy_groups_per_scene") or "n/a"),
)


def to_markdown(rows: list[dict]) -> str:
    header = "| | " + " | ".join(r["dataset"] for r in rows) + " |"
    lines = ["# World statistics", "",
             "Computed by `python -m steps.world stats` from each split's episode files (and, for our worlds, "
             "scene files). Episode files list only goal objects, so for real data the distractor counts are "
             "lower bounds.", "", header, "|---" * (len(rows) + 1) + "|"]
    for label, show in MARKDOWN_ROWS:
        lines.append(f"| {label} | " + " | ".join(show(r) for r in rows) + " |")
    lines += ["", "## Targets (issue 17)", "", header, "|---" * (len(rows) + 1) + "|"]
    for key, rule in TARGETS.items():
        op, bound = rule
        shown = f"{bound[0]}-{bound[1]}" if op == "in" else f"{op} {bound}"
        marks = []
        for r in rows:
            ok = meets(r[key], rule)
            marks.append(f"{_fmt(r[key])} {'yes' if ok else ('n/a' if ok is None else 'NO')}")
        lines.append(f"| {key} ({shown}) | " + " | ".join(marks) + " |")
    return "\n".join(lines) + "\n"


def to_csv(rows: list[dict]) -> str:
    columns: list[str] = []
    for r in rows:
        columns += [k for k in r if k not in columns]
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=columns, lineterminator="\n", restval="")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: (f"{v:.4f}" if isinstance(v, float) else v) for k, v in r.items()})
    return out.getvalue()


def write_tables(rows: list[dict], csv_path: Path, markdown_path: Path | None) -> None:
    write_text(csv_path, to_csv(rows))
    if markdown_path is not None:
        write_text(markdown_path, to_markdown(rows))
