"""Typed hyper-parameters of the world stage, filled from the validated config (defaults: the schema)."""

from __future__ import annotations

from ..params import build
from .episodes import EpisodeParams
from .navgrid import NavGridParams
from .scene import SceneParams


def scene_params(config: dict) -> SceneParams:
    # navigable_m2 is the redraw acceptance range of steps.world.__main__.build_scene, not a drawing parameter.
    drawing = {k: v for k, v in config["world"]["scene"].items() if k != "navigable_m2"}
    return build(SceneParams, {**drawing, "agent_radius": config["agent"]["radius"]}, "world.scene")


def navgrid_params(config: dict) -> NavGridParams:
    agent = config["agent"]
    return build(NavGridParams, {**config["world"]["navgrid"], "agent_radius": agent["radius"],
                                 "agent_height": agent["height"]}, "world.navgrid")


def episode_params(config: dict) -> EpisodeParams:
    return build(EpisodeParams, {**config["world"]["episodes"], "sensor_height": config["agent"]["sensor_height"]},
                 "world.episodes")
