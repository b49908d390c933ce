"""habitat-lab's navigation metrics on hand-built trajectories, values worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from steps.sim.interface import Action
from steps.sim.metrics import EpisodeMeasures, episode_metrics, summarise

F, L, R, S = Action.MOVE_FORWARD, Action.TURN_LEFT, Action.TURN_RIGHT, Action.STOP


def test_straight_path_to_the_goal_is_perfect():
    # 8 forward steps of 0.25 m along +x from d0 = 2 m, then STOP on the view point.
    positions = [[0.25 * k, 0.0, 0.0] for k in range(9)] + [[2.0, 0.0, 0.0]]
    distances = [2.0 - 0.25 * k for k in range(9)] + [0.0]
    m = episode_metrics(positions, distances, [F] * 8 + [S], [False] * 9, success_distance=0.1)
    assert m.success == 1.0
    assert m.path_length == pytest.approx(2.0)
    assert m.spl == pytest.approx(1.0)  # 1 * 2 / max(2, 2)
    assert m.soft_spl == pytest.approx(1.0)  # (1 - 0/2) * 1
    assert m.num_steps == 9 and m.collisions == 0 and m.distance_to_goal == 0.0 and m.stop_called


def test_detour_with_turns_and_a_collision():
    # d0 = 1 m. Path: 4 x 0.25 m along +z (1.0), turn, a blocked forward (0.1 m), 6 x 0.25 m along +x (1.5),
    # STOP at 0.05 m from a view point. L = 1.0 + 0.1 + 1.5 = 2.6 m.
    positions = [[0.0, 0.0, 0.0]]
    actions, collided = [], []
    for _ in range(4):
        positions.append([0.0, 0.0, positions[-1][2] + 0.25]); actions.append(F); collided.append(False)
    positions.append(positions[-1]); actions.append(R); collided.append(False)
    positions.append([0.1, 0.0, 1.0]); actions.append(F); collided.append(True)
    for _ in range(6):
        positions.append([positions[-1][0] + 0.25, 0.0, 1.0]); actions.append(F); collided.append(False)
    positions.append(positions[-1]); actions.append(S); collided.append(False)
    distances = np.linspace(1.0, 0.05, len(positions) - 1).tolist() + [0.05]
    m = episode_metrics(positions, distances, actions, collided, success_distance=0.1)
    assert m.path_length == pytest.approx(2.6)
    assert m.success == 1.0
    assert m.spl == pytest.approx(1.0 / 2.6)  # d0 / max(d0, L)
    assert m.soft_spl == pytest.approx((1 - 0.05 / 1.0) * (1.0 / 2.6))
    assert m.num_steps == 13 and m.collisions == 1


def test_stop_at_exactly_the_success_distance_fails():
    # habitat-lab: success needs distance_to_goal < success_distance (strict).
    m = episode_metrics([[0, 0, 0], [0.5, 0, 0], [0.5, 0, 0]], [0.6, 0.1, 0.1], [F, S], [False, False], 0.1)
    assert m.success == 0.0 and m.spl == 0.0
    assert m.soft_spl == pytest.approx((1 - 0.1 / 0.6) * 0.6 / 0.6)  # L = 0.5 < d0 = 0.6: ratio 1


def test_no_stop_no_success_even_on_the_goal():
    m = episode_metrics([[0, 0, 0], [0.25, 0, 0]], [0.25, 0.0], [F], [False], 0.1)
    assert not m.stop_called and m.success == 0.0 and m.spl == 0.0
    assert m.soft_spl == pytest.approx(1.0)  # soft success needs no STOP: (1 - 0) * 0.25 / 0.25


def test_soft_success_is_zero_past_the_start_distance():
    m = episode_metrics([[0, 0, 0], [-0.25, 0, 0], [-0.25, 0, 0]], [1.0, 1.25, 1.25], [F, S], [False, False], 0.1)
    assert m.soft_spl == 0.0 and m.success == 0.0


def test_euclidean_path_length_counts_diagonal_steps():
    step = 0.25 / math.sqrt(2)
    positions = [[0, 0, 0], [step, 0, -step], [2 * step, 0, -2 * step], [2 * step, 0, -2 * step]]
    m = episode_metrics(positions, [0.6, 0.35, 0.09, 0.09], [F, F, S], [False] * 3, 0.1)
    assert m.path_length == pytest.approx(0.5)
    assert m.spl == pytest.approx(0.6 / 0.6)  # L = 0.5 < d0


def test_zero_start_distance():
    m = episode_metrics([[0, 0, 0], [0, 0, 0]], [0.0, 0.0], [S], [False], 0.1)
    assert m.success == 1.0 and m.spl == 1.0 and m.soft_spl == 1.0


def test_streaming_measures_match_the_batch_function():
    rng = np.random.default_rng(0)
    positions = np.cumsum(rng.normal(scale=0.2, size=(12, 3)), axis=0)
    distances = np.abs(rng.normal(size=12)) + 0.05
    actions = [F, L, F, R, F, F, L, F, F, R, S]
    collided = [bool(c) for c in rng.integers(0, 2, 11)]
    batch = episode_metrics(positions, distances, actions, collided, 0.1)
    stream = EpisodeMeasures(0.1)
    stream.reset(positions[0], distances[0])
    for t, a in enumerate(actions):
        stream.update(a, positions[t + 1], distances[t + 1], collided[t])
    assert stream.result() == batch
    assert batch.collisions == sum(collided)


def test_summary_means():
    rows = [{"distance_to_goal": 0.0, "success": 1.0, "spl": 0.5, "soft_spl": 0.5, "num_steps": 10, "collisions": 0},
            {"distance_to_goal": 2.0, "success": 0.0, "spl": 0.0, "soft_spl": 0.25, "num_steps": 30, "collisions": 4}]
    s = summarise(rows)
    assert s == {"distance_to_goal": 1.0, "success": 0.5, "spl": 0.25, "soft_spl": 0.375, "num_steps": 20.0, "collisions": 2.0}


def test_mismatched_lengths_are_rejected():
    with pytest.raises(ValueError):
        episode_metrics([[0, 0, 0]], [1.0], [F], [False], 0.1)


def test_documented_simulator_config_block_is_the_default():
    """docs/simulator.md's YAML block and the schema's defaults agree."""
    import re
    from pathlib import Path

    import yaml

    from steps import config as cfg
    from steps.sim.params import simulator_params

    text = (Path(__file__).resolve().parents[1] / "docs" / "simulator.md").read_text()
    block = re.search(r"```yaml\n(simulator:.*?)```", text, re.S).group(1)
    documented = yaml.safe_load(block)
    assert documented["simulator"] == cfg.validate({})["simulator"]
    assert simulator_params(cfg.validate(documented)) == simulator_params(cfg.validate({}))
