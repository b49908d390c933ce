"""The goal verifier of the GaussNav agent (navigation.verify) with the real DISK + LightGlue and RANSAC:
a live frame showing the goal object from a view point scores far above one of another object."""

from __future__ import annotations

import math

import numpy as np

from steps import config as cfg
from steps.agents.verify import GoalVerifier, VerifyParams
from steps.datasets.iin import read_split
from steps.geometry import quat_from_yaw
from steps.goals import render_goal_images, write_goal_images
from steps.matching.params import matching_params
from steps.sim.factory import open_simulator
from steps.sim.interface import AgentState
from steps.sim.params import simulator_params


def _facing(position, target) -> np.ndarray:
    """The yaw-only rotation (quaternion) that makes the agent at ``position`` look at ``target``."""
    d = np.asarray(target, float) - np.asarray(position, float)
    return quat_from_yaw(math.atan2(-d[0], -d[2]))


def test_a_view_of_the_goal_object_verifies_and_another_object_does_not(tiny_world, tmp_path):
    episodes = read_split(tiny_world.episodes_root, tiny_world.split)[tiny_world.scene].episodes
    sim = open_simulator(simulator_params(tiny_world.config), episodes[0], tiny_world.scene_paths.directory)
    try:
        goals = render_goal_images(sim, tiny_world.scene, episodes, progress=False)
        write_goal_images(tmp_path / "goal_images.h5", goals)
        # The agent's own camera at a view point of each episode's goal object, facing its centre.
        frames = {}
        for e in episodes:
            point = np.array(e.goal.view_points[0].position, float)
            sim.reset(e, render=False)
            sim.set_agent_state(AgentState(point, np.asarray(_facing(point, e.goal.position), float)))
            frames[e.goal_object_id] = sim.observe(render=True).rgb
    finally:
        sim.close()
    config = cfg.load(cfg.DEFAULT_CONFIG_PATH)
    verifier = GoalVerifier(VerifyParams(True, 30, 3, 320), matching_params(config), tmp_path / "goal_images.h5")
    by_object = {}
    for e in episodes:
        by_object.setdefault(e.goal_object_id, e)
    assert len(by_object) >= 2, "the tiny world's episodes must have two goal objects for this test"
    (a, ea), (b, _) = list(by_object.items())[:2]
    own, other = verifier.score(ea.episode_id, frames[a]), verifier.score(ea.episode_id, frames[b])
    assert own >= 30 and own > 3 * max(other, 1), (own, other)
    assert verifier.score(ea.episode_id, frames[a]) == own  # deterministic
    assert len(verifier._goal_features) == 1  # the goal image's features were extracted once
