"""The tiny synthetic world for the simulator tests, built once per test session.

``world_fixture(request, tmp_path_factory)`` returns the shared ``tiny_world`` fixture of
tests/conftest.py when there is one, else builds the same world here (same attributes). Set
``SIM_TEST_WORLD=DIR`` to build into and reuse DIR across sessions instead (development).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import pytest

from steps import config as cfg
from steps.datasets.iin import write_scene_episodes, write_split_index
from steps.world.__main__ import build_episodes, build_scene
from steps.world.files import ScenePaths, write_scene

SPLIT = "val"
_CACHE: dict[str, "TinyWorld"] = {}


@dataclass
class TinyWorld:
    config: dict
    split: str
    scene: str
    scene_paths: ScenePaths
    episodes_root: Path


def tiny_world(tmp_root: Path) -> TinyWorld:
    if "world" in _CACHE:
        return _CACHE["world"]
    root = Path(os.environ.get("SIM_TEST_WORLD") or tmp_root)
    config = cfg.variant_config(cfg.load(cfg.DEFAULT_CONFIG_PATH, [cfg.REPO_ROOT / "config" / "tiny.yaml"]), cfg.BASE_VARIANT)
    scene = cfg.scene_names(config, SPLIT)[0]
    paths = ScenePaths(root / "scene" / scene, scene)
    episodes_root = root / "episodes"
    content_file = episodes_root / SPLIT / "content" / f"{scene}.json.gz"
    if not content_file.exists():
        scene_obj, grid, seed = build_scene(config, SPLIT, scene)
        write_scene(paths, scene_obj, grid, seed)
        content, renderer = build_episodes(config, SPLIT, scene, paths)
        renderer.release()
        write_scene_episodes(content_file, content)
        write_split_index(episodes_root / SPLIT / f"{SPLIT}.json.gz")
    _CACHE["world"] = TinyWorld(config, SPLIT, scene, paths, episodes_root)
    return _CACHE["world"]


def world_fixture(request, tmp_path_factory):
    """The session's tiny world: SIM_TEST_WORLD, else conftest's ``tiny_world``, else built here."""
    if not os.environ.get("SIM_TEST_WORLD"):
        try:
            return request.getfixturevalue("tiny_world")
        except pytest.FixtureLookupError:
            pass
    return tiny_world(tmp_path_factory.mktemp("sim_world"))
