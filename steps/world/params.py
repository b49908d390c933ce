"""Typed hyper-parameters of the world stage, filled from the validated config."""

from __future__ import annotations

from .episodes import EpisodeParams
from .navgrid import NavGridParams
from .scene import SceneParams


def scene_params(config: dict) -> SceneParams:
    s = config["world"]["scene"]
    return SceneParams(
        area_m2=tuple(s["area_m2"]), rooms=tuple(s["rooms"]), wall_height=s["wall_height"], door_width=s["door_width"],
        chairs_per_dining_table=tuple(s["chairs_per_dining_table"]), clearance=s["clearance"],
        agent_radius=config["agent"]["radius"],
    )


def navgrid_params(config: dict) -> NavGridParams:
    n = config["world"]["navgrid"]
    return NavGridParams(cell=n["cell"], agent_radius=config["agent"]["radius"], agent_height=config["agent"]["height"],
                         obstacle_min_height=n["obstacle_min_height"])


def episode_params(config: dict) -> EpisodeParams:
    e = dict(config["world"]["episodes"])
    for key in ("hfov_range", "camera_height_range", "camera_distance_range", "geodesic_range"):
        e[key] = tuple(e[key])
    return EpisodeParams(sensor_height=config["agent"]["sensor_height"], **e)
