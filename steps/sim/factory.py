"""Opening a scene's simulator for an episode, on the configured backend."""

from __future__ import annotations

from pathlib import Path

from ..datasets.iin import Episode
from ..world.files import ScenePaths
from .interface import Simulator, SimulatorParams


def find_scene_paths(scene_dir: Path, episode: Episode) -> ScenePaths:
    """The synthetic scene of ``episode`` under ``scene_dir``.

    ``scene_dir`` may be the scene's own folder (holding ``<SceneID>.glb``), a folder of scene
    folders (``<dir>/<SceneID>/``), or the scene-datasets root the episode's ``scene_id`` is
    relative to (``results/world/scene_datasets``).
    """
    scene_dir = Path(scene_dir)
    name = episode.scene_name
    for directory in (scene_dir, scene_dir / name, (scene_dir / episode.scene_id).parent):
        if (directory / f"{name}.glb").exists():
            return ScenePaths(directory, name)
    raise FileNotFoundError(f"no {name}.glb in {scene_dir}, {scene_dir / name} or {(scene_dir / episode.scene_id).parent}")


def open_simulator(params: SimulatorParams, episode: Episode, scene_dir: Path | None = None) -> Simulator:
    """A simulator of ``episode``'s scene: the built-in one (files under ``scene_dir``) or habitat-sim."""
    if params.backend == "builtin":
        from .builtin import BuiltinSimulator

        if scene_dir is None:
            raise ValueError("the built-in backend needs the scene directory (--scene-dir)")
        return BuiltinSimulator(params, find_scene_paths(scene_dir, episode))
    from .habitat import HabitatSimulator

    return HabitatSimulator.for_episode(params, episode, scenes_dir=scene_dir)
