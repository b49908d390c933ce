"""The episode runner and its command line: tables, columns, and metrics recomputed from trajectories."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from steps.datasets.iin import read_split
from steps.navigation.__main__ import main
from steps.sim.builtin import BuiltinSimulator
from steps.sim.factory import find_scene_paths, open_simulator
from steps.sim.interface import Action
from steps.sim.metrics import episode_metrics
from steps.sim.params import simulator_params
from steps.navigation.runner import METRICS_COLUMNS, TRAJECTORY_COLUMNS, read_metrics, run_episode, run_episodes



def _small(config):
    """Simulator params with a small camera (these tests check bookkeeping, not images)."""
    params = simulator_params(config)
    return replace(params, sensor=replace(params.sensor, width=96, height=128))


@pytest.fixture(scope="module")
def episodes(tiny_world):
    return read_split(tiny_world.episodes_root, tiny_world.split)[tiny_world.scene].episodes


class Scripted:
    """Turns left twice, walks forward 6 times (into whatever is there), STOPs; looks at every frame."""

    def __init__(self):
        self.seen = []

    def reset(self, episode, observation):
        self.plan = [Action.TURN_LEFT] * 2 + [Action.MOVE_FORWARD] * 6 + [Action.STOP]
        self.seen = [observation]

    def act(self, observation):
        self.seen.append(observation)
        return self.plan.pop(0)


class Wanderer:
    """Never stops (and needs no images)."""

    uses_observations = False

    def reset(self, episode, observation):
        pass

    def act(self, observation):
        return "turn_left"


def test_scripted_episode_metrics_match_a_hand_recomputation(tiny_world, episodes):
    with BuiltinSimulator(_small(tiny_world.config), tiny_world.scene_paths) as sim:
        agent = Scripted()
        e = episodes[0]
        result = run_episode(sim, agent, e)
        rows = result.trajectory
        assert [r["step"] for r in rows] == list(range(10))
        assert [r["action"] for r in rows] == [""] + ["turn_left"] * 2 + ["move_forward"] * 6 + ["stop"]
        assert all(o.rgb is not None for o in agent.seen)  # agents get images unless they opt out
        xyz = np.array([[r["x"], r["y"], r["z"]] for r in rows])
        goals = np.array([v.position for v in e.goal.view_points])
        distances = [sim.geodesic_distance(p, goals) for p in xyz]
        # By hand: L is the sum of the step displacements, d0 the dataset's geodesic distance.
        L = float(np.linalg.norm(np.diff(xyz, axis=0), axis=1).sum())
        m = result.metrics
        assert m.path_length == pytest.approx(L)
        assert m.start_distance_to_goal == pytest.approx(e.geodesic_distance)
        assert m.num_steps == 9 and m.collisions == sum(r["collided"] for r in rows)
        assert m.distance_to_goal == pytest.approx(distances[-1])
        assert m.success == float(distances[-1] < 0.1)
        assert m.soft_spl == pytest.approx(max(0, 1 - distances[-1] / distances[0]) * distances[0] / max(distances[0], L))
        recomputed = episode_metrics(xyz, distances, [r["action"] for r in rows[1:]], [r["collided"] for r in rows[1:]], 0.1)
        assert recomputed == m


def test_episodes_end_at_max_steps_without_success(tiny_world, episodes):
    with BuiltinSimulator(simulator_params(tiny_world.config), tiny_world.scene_paths) as sim:
        result = run_episode(sim, Wanderer(), episodes[0], max_steps=7)
    assert result.metrics.num_steps == 7 and not result.metrics.stop_called and result.metrics.success == 0.0
    assert len(result.trajectory) == 8


def test_run_episodes_tables(tiny_world, episodes):
    params = _small(tiny_world.config)
    metrics, trajectories = run_episodes(
        episodes[:2], lambda e: open_simulator(params, e, tiny_world.scene_paths.directory.parent),
        lambda sim: Scripted(), progress=False)
    assert list(metrics.columns) == list(METRICS_COLUMNS) and len(metrics) == 2
    assert list(trajectories.columns) == list(TRAJECTORY_COLUMNS) and len(trajectories) == 20
    assert (metrics["num_steps"] == 9).all()


def test_find_scene_paths_accepts_the_three_layouts(tiny_world, episodes, tmp_path):
    paths = tiny_world.scene_paths
    for where in (paths.directory, paths.directory.parent):
        assert find_scene_paths(where, episodes[0]).glb == paths.glb
    with pytest.raises(FileNotFoundError):
        find_scene_paths(tmp_path, episodes[0])


def test_command_line_writes_both_tables(tiny_world, tmp_path):
    out_m, out_t, log = tmp_path / "m.csv", tmp_path / "t.csv", tmp_path / "run.log"
    config_json = json.dumps(tiny_world.config)
    code = main(["--episodes-root", str(tiny_world.episodes_root), "--split", tiny_world.split,
                 "--scene-dir", str(tiny_world.scene_paths.directory), "--out-metrics", str(out_m),
                 "--out-trajectories", str(out_t), "--config-json", config_json, "--log", str(log)])
    assert code == 0
    metrics = read_metrics(out_m)
    trajectories = pd.read_csv(out_t, dtype={"episode_id": str}, keep_default_na=False)
    assert list(metrics.columns) == list(METRICS_COLUMNS)
    assert list(trajectories.columns) == list(TRAJECTORY_COLUMNS)
    assert metrics["success"].mean() == 1.0  # the oracle
    assert len(trajectories) == int((metrics["num_steps"] + 1).sum())
    assert set(trajectories["action"]) <= {"", "stop", "move_forward", "turn_left", "turn_right"}
    assert "success 1.000" in log.read_text()


def test_command_line_reports_errors(tiny_world, tmp_path, capsys):
    code = main(["--episodes-root", str(tmp_path), "--split", "val", "--scene-dir", str(tmp_path),
                 "--out-metrics", str(tmp_path / "m.csv"), "--out-trajectories", str(tmp_path / "t.csv"),
                 "--config-json", json.dumps(tiny_world.config)])
    assert code == 2 and "does not exist" in capsys.readouterr().err
