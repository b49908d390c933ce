"""The Instance ImageGoal Navigation (IIN v3) episode dataset, read and written in habitat's layout.

``{root}/{split}/{split}.json.gz`` holds ``{"episodes": []}``; the episodes live per scene in
``{root}/{split}/content/<SceneID>.json.gz`` as ``{"goals": {...}, "episodes": [...]}``. Keys,
types and key order follow habitat-lab's files (``../shared/fixtures/iin_hm3d_v3_val_mini``).
This one reader serves our synthetic datasets and real HM3D ones unchanged.
"""

from __future__ import annotations

import gzip
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

GOAL_KEYS = ("position", "object_id", "object_name", "object_category", "object_surface_area", "view_points", "image_goals")
VIEW_POINT_KEYS = ("agent_state", "iou")
AGENT_STATE_KEYS = ("position", "rotation")
IMAGE_GOAL_KEYS = ("position", "rotation", "frame_coverage", "object_coverage", "hfov", "image_dimensions")
EPISODE_KEYS = (
    "episode_id", "scene_id", "scene_dataset_config", "additional_obj_config_paths", "start_position",
    "start_rotation", "info", "goals", "object_category", "goal_object_id", "goal_image_id",
)
INFO_KEYS = ("geodesic_distance", "euclidean_distance")

# The six goal categories of the IIN benchmark (habitat-lab's InstanceImageNav v3 on HM3D), in the
# order the method's semantic classes 1..6 use.
GOAL_CATEGORIES: tuple[str, ...] = ("chair", "sofa", "plant", "bed", "toilet", "tv_monitor")


class DatasetFormatError(ValueError):
    """An episode file that does not follow the IIN schema; the message names file and key."""


@dataclass
class ViewPoint:
    position: list[float]  # [x, y, z] metres, an agent (floor) position
    rotation: list[float]  # [x, y, z, w], yaw only, facing the object
    iou: float  # visibility score of the object from here

    def to_json(self) -> dict:
        return {"agent_state": {"position": list(self.position), "rotation": list(self.rotation)}, "iou": self.iou}


@dataclass
class ImageGoal:
    position: list[float]  # [x, y, z] metres, the goal camera's position
    rotation: list[float]  # [x, y, z, w], the goal camera's orientation (habitat camera: -z forward)
    frame_coverage: float  # fraction of the image covered by the object
    object_coverage: float  # fraction of the object visible in the image
    hfov: int  # degrees
    image_dimensions: list[int]  # [H, W]

    def to_json(self) -> dict:
        return {k: getattr(self, k) for k in IMAGE_GOAL_KEYS}


@dataclass
class Goal:
    position: list[float]  # object AABB centre
    object_id: int
    object_name: str
    object_category: str
    object_surface_area: float  # m^2
    view_points: list[ViewPoint]
    image_goals: list[ImageGoal]

    def to_json(self) -> dict:
        return {
            "position": list(self.position),
            "object_id": self.object_id,
            "object_name": self.object_name,
            "object_category": self.object_category,
            "object_surface_area": self.object_surface_area,
            "view_points": [v.to_json() for v in self.view_points],
            "image_goals": [g.to_json() for g in self.image_goals],
        }


@dataclass
class Episode:
    episode_id: str
    scene_id: str
    scene_dataset_config: str
    start_position: list[float]
    start_rotation: list[float]  # [x, y, z, w]
    geodesic_distance: float
    euclidean_distance: float
    object_category: str
    goal_object_id: str
    goal_image_id: int
    additional_obj_config_paths: list[str] = field(default_factory=list)
    goal: Goal | None = None  # resolved from the content file's goals

    @property
    def scene_name(self) -> str:
        """The SceneID, e.g. ``TEEsavR23oF`` for ``hm3d_v0.2/.../TEEsavR23oF.basis.glb``."""
        return Path(self.scene_id).name.split(".")[0]

    @property
    def goal_key(self) -> str:
        return f"{self.scene_name}_{self.goal_object_id}"

    @property
    def image_goal(self) -> ImageGoal:
        assert self.goal is not None
        return self.goal.image_goals[self.goal_image_id]

    def to_json(self) -> dict:
        return {
            "episode_id": self.episode_id,
            "scene_id": self.scene_id,
            "scene_dataset_config": self.scene_dataset_config,
            "additional_obj_config_paths": list(self.additional_obj_config_paths),
            "start_position": list(self.start_position),
            "start_rotation": list(self.start_rotation),
            "info": {"geodesic_distance": self.geodesic_distance, "euclidean_distance": self.euclidean_distance},
            "goals": [],
            "object_category": self.object_category,
            "goal_object_id": self.goal_object_id,
            "goal_image_id": self.goal_image_id,
        }


@dataclass
class SceneEpisodes:
    """One content file: the goals of a scene and its episodes."""

    goals: dict[str, Goal]
    episodes: list[Episode]

    def to_json(self) -> dict:
        return {"goals": {k: g.to_json() for k, g in self.goals.items()}, "episodes": [e.to_json() for e in self.episodes]}


# ----------------------------------------------------------------------------- parsing

def _require(obj: Any, keys: tuple[str, ...], where: str, path: Path, exact: bool = True) -> None:
    if not isinstance(obj, dict):
        raise DatasetFormatError(f"{path}: {where} should be an object, got {type(obj).__name__}")
    missing = [k for k in keys if k not in obj]
    if missing:
        raise DatasetFormatError(f"{path}: {where} lacks key(s) {missing}")
    extra = [k for k in obj if k not in keys]
    if exact and extra:
        raise DatasetFormatError(f"{path}: {where} has unknown key(s) {extra} (habitat-lab rejects them)")


def _floats(value: Any, n: int, where: str, path: Path) -> list[float]:
    if not isinstance(value, list) or len(value) != n or not all(isinstance(v, (int, float)) for v in value):
        raise DatasetFormatError(f"{path}: {where} should be a list of {n} numbers, got {value!r:.80}")
    return [float(v) for v in value]


def _number(value: Any, where: str, path: Path) -> float:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise DatasetFormatError(f"{path}: {where} should be a number, got {value!r:.80}")
    return float(value)


def _parse_goal(key: str, raw: Any, path: Path) -> Goal:
    where = f"goals[{key!r}]"
    _require(raw, GOAL_KEYS, where, path)
    view_points = []
    for k, vp in enumerate(raw["view_points"]):
        _require(vp, VIEW_POINT_KEYS, f"{where}.view_points[{k}]", path)
        _require(vp["agent_state"], AGENT_STATE_KEYS, f"{where}.view_points[{k}].agent_state", path)
        view_points.append(ViewPoint(
            _floats(vp["agent_state"]["position"], 3, f"{where}.view_points[{k}].agent_state.position", path),
            _floats(vp["agent_state"]["rotation"], 4, f"{where}.view_points[{k}].agent_state.rotation", path),
            _number(vp["iou"], f"{where}.view_points[{k}].iou", path),
        ))
    image_goals = []
    for k, ig in enumerate(raw["image_goals"]):
        w = f"{where}.image_goals[{k}]"
        _require(ig, IMAGE_GOAL_KEYS, w, path)
        dims = ig["image_dimensions"]
        if not (isinstance(dims, list) and len(dims) == 2 and all(isinstance(d, int) for d in dims)):
            raise DatasetFormatError(f"{path}: {w}.image_dimensions should be [H, W] integers, got {dims!r}")
        image_goals.append(ImageGoal(
            _floats(ig["position"], 3, f"{w}.position", path), _floats(ig["rotation"], 4, f"{w}.rotation", path),
            _number(ig["frame_coverage"], f"{w}.frame_coverage", path), _number(ig["object_coverage"], f"{w}.object_coverage", path),
            int(_number(ig["hfov"], f"{w}.hfov", path)), [int(d) for d in dims],
        ))
    if not isinstance(raw["object_id"], int):
        raise DatasetFormatError(f"{path}: {where}.object_id should be an integer")
    return Goal(_floats(raw["position"], 3, f"{where}.position", path), raw["object_id"], str(raw["object_name"]),
                str(raw["object_category"]), _number(raw["object_surface_area"], f"{where}.object_surface_area", path),
                view_points, image_goals)


def _parse_episode(k: int, raw: Any, goals: dict[str, Goal], path: Path) -> Episode:
    where = f"episodes[{k}]"
    _require(raw, EPISODE_KEYS, where, path)
    _require(raw["info"], INFO_KEYS, f"{where}.info", path, exact=False)
    episode = Episode(
        episode_id=str(raw["episode_id"]), scene_id=str(raw["scene_id"]), scene_dataset_config=str(raw["scene_dataset_config"]),
        start_position=_floats(raw["start_position"], 3, f"{where}.start_position", path),
        start_rotation=_floats(raw["start_rotation"], 4, f"{where}.start_rotation", path),
        geodesic_distance=_number(raw["info"]["geodesic_distance"], f"{where}.info.geodesic_distance", path),
        euclidean_distance=_number(raw["info"]["euclidean_distance"], f"{where}.info.euclidean_distance", path),
        object_category=str(raw["object_category"]), goal_object_id=str(raw["goal_object_id"]),
        goal_image_id=int(raw["goal_image_id"]), additional_obj_config_paths=list(raw["additional_obj_config_paths"]),
    )
    if episode.goal_key not in goals:
        raise DatasetFormatError(f"{path}: {where} names goal {episode.goal_key!r}, which the file's goals lack")
    episode.goal = goals[episode.goal_key]
    if not 0 <= episode.goal_image_id < len(episode.goal.image_goals):
        raise DatasetFormatError(f"{path}: {where}.goal_image_id {episode.goal_image_id} is out of range for goal {episode.goal_key!r}")
    return episode


def _load_json_gz(path: Path) -> Any:
    try:
        with gzip.open(path, "rt") as f:
            return json.load(f)
    except FileNotFoundError:
        raise
    except (OSError, EOFError, json.JSONDecodeError) as error:
        raise DatasetFormatError(f"{path}: not a readable gzipped JSON file ({error})") from error


def read_scene_episodes(path: Path) -> SceneEpisodes:
    """Read one ``content/<SceneID>.json.gz`` file."""
    path = Path(path)
    raw = _load_json_gz(path)
    _require(raw, ("goals", "episodes"), "the top level", path, exact=False)
    goals = {key: _parse_goal(key, g, path) for key, g in raw["goals"].items()}
    episodes = [_parse_episode(k, e, goals, path) for k, e in enumerate(raw["episodes"])]
    return SceneEpisodes(goals, episodes)


def read_split(root: Path, split: str) -> dict[str, SceneEpisodes]:
    """All scenes of a split: ``{SceneID: SceneEpisodes}``, in file-name order."""
    split_dir = Path(root) / split
    index = split_dir / f"{split}.json.gz"
    if not index.exists():
        raise FileNotFoundError(f"episode dataset index {index} does not exist")
    top = _load_json_gz(index)
    _require(top, ("episodes",), "the top level", index, exact=False)
    scenes = {}
    for content in sorted((split_dir / "content").glob("*.json.gz")):
        scenes[content.name.split(".")[0]] = read_scene_episodes(content)
    return scenes


def write_json_gz(path: Path, payload: dict) -> None:
    """Write gzipped JSON through a temporary file (deterministic: no timestamp in the gzip header)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    data = json.dumps(payload).encode()
    with open(tmp, "wb") as raw, gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as f:
        f.write(data)
    os.replace(tmp, path)


def write_scene_episodes(path: Path, content: SceneEpisodes) -> None:
    write_json_gz(path, content.to_json())


def write_split_index(path: Path) -> None:
    write_json_gz(path, {"episodes": []})
