"""Goal images (real renders of the tiny world), grounding and the metrics summary with intervals."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from steps.datasets.iin import read_split
from steps.evaluation.metrics import (bootstrap_interval, main as metrics_main, mcnemar_exact, paired_difference,
                                      summarise_metrics)
from steps.goals import GoalImages, GoalImagesFileError, distinct_goals, read_goal_images, render_goal_images, write_goal_images
from steps.goals.__main__ import main as goals_main
from steps.agents.gaussnav import read_candidates_table
from steps.grounding import (GroundingParams, ground_episodes, ground_members, largest_cluster, oracle_goal, read_goals,
                             write_goals)
from steps.grounding.run import ground_candidates
from steps.grounding.table import write_candidates
from steps.sim.factory import open_simulator
from steps.sim.params import simulator_params

PARAMS = GroundingParams(source="match", eps=0.1, min_samples=5, trim_percent=2.0, candidates=2)


# -- goal images ----------------------------------------------------------------------------------------------------
def test_goal_images_render_once_per_goal_image_and_round_trip(tiny_world, tmp_path):
    episodes = read_split(tiny_world.episodes_root, tiny_world.split)[tiny_world.scene].episodes
    keys, goal_index = distinct_goals(episodes)
    assert len(keys) == len(set(keys)) and len(goal_index) == len(episodes)
    for e, row in zip(episodes, goal_index):
        assert keys[row] == (str(e.goal_object_id), int(e.goal_image_id))
    sim = open_simulator(simulator_params(tiny_world.config), episodes[0], tiny_world.scene_paths.directory)
    try:
        goals = render_goal_images(sim, tiny_world.scene, episodes, progress=False)
        again = sim.render_goal_image(episodes[-1].image_goal)
    finally:
        sim.close()
    h, w = episodes[0].image_goal.image_dimensions
    assert goals.images.shape == (len(keys), h, w, 3) and goals.images.std() > 10
    np.testing.assert_array_equal(goals.images[goal_index[-1]], again)  # the goal sensor's image, deterministic
    path = tmp_path / "goal_images.h5"
    write_goal_images(path, goals)
    back = read_goal_images(path)
    np.testing.assert_array_equal(back.images, goals.images)
    assert back.goal_object_id == goals.goal_object_id and back.category == goals.category
    assert back.goal_index_of(episodes[-1].episode_id) == goal_index[-1]


def test_goal_images_cli_and_bad_files(tiny_world, tmp_path, capsys):
    content = tiny_world.episodes_root / tiny_world.split / "content" / f"{tiny_world.scene}.json.gz"
    out = tmp_path / "g.h5"
    assert goals_main(["--episodes", str(content), "--scene-dir", str(tiny_world.scene_paths.directory), "--out", str(out),
                       "--configfile", "config/config.yaml", "config/tiny.yaml"]) == 0
    assert len(read_goal_images(out, images=False)) >= 1
    assert goals_main(["--episodes", str(tmp_path / "none.json.gz"), "--scene-dir", ".", "--out", str(tmp_path / "x.h5")]) == 2
    assert "none.json.gz" in capsys.readouterr().err and not (tmp_path / "x.h5").exists()
    (tmp_path / "bad.h5").write_bytes(b"not hdf5")
    with pytest.raises(GoalImagesFileError, match="bad.h5"):
        read_goal_images(tmp_path / "bad.h5")


def test_goal_images_writer_refuses_inconsistent_tables(tmp_path):
    goals = GoalImages("S", np.zeros((2, 4, 4, 3), np.uint8), ["1", "2"], np.array([0, 0]), np.array([90.0, 90.0]),
                       ["chair", "bed"], ["0", "1"], np.array([0, 2], np.int32))
    with pytest.raises(ValueError, match="out of range"):
        write_goal_images(tmp_path / "g.h5", goals)
    assert not (tmp_path / "g.h5").exists()


# -- grounding ------------------------------------------------------------------------------------------------------
def test_grounding_drops_stray_members_and_trims_the_box():
    rng = np.random.default_rng(0)
    body = rng.uniform([1.0, 0.0, 2.0], [1.6, 0.8, 2.5], size=(3000, 3))  # a 0.6 x 0.8 x 0.5 m object, ~4 cm apart
    strays = np.array([[4.0, 0.5, 2.2], [4.05, 0.5, 2.2], [-2.0, 1.0, 0.0]])  # mislabelled Gaussians far away
    goal = ground_members(np.concatenate([body, strays]), PARAMS)
    assert goal.members_kept == 3000
    np.testing.assert_allclose(goal.center, body.mean(axis=0))
    assert np.all(goal.box_min >= [0.99, -0.01, 1.99]) and np.all(goal.box_max <= [1.61, 0.81, 2.51])
    assert largest_cluster(np.zeros((0, 3)), 0.1, 5).shape == (0,)
    lonely = ground_members(np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]), PARAMS)  # no cluster: kept whole
    assert lonely.members_kept == 2


class _Episode:
    def __init__(self, episode_id, object_id):
        self.episode_id, self.goal_object_id, self.scene_name = episode_id, object_id, "SceneA"
        self.object_category = "chair"


def test_ground_episodes_rows_and_evaluation_columns(tmp_path):
    episodes = [_Episode("0", "7"), _Episode("1", "9"), _Episode("2", "7")]
    selections = pd.DataFrame({"episode_id": ["0", "1", "2"], "predicted_category": ["chair", "bed", "chair"],
                               "candidates": [2, 0, 2], "selected_instance": [1, -1, 0], "best_matches": [80, 0, 40],
                               "second_matches": [20, 0, 30], "seconds": [0.5, 0.0, 0.4],
                               "ranking": ["1;0", "", "0;1"]})
    members = {0: np.array([[0.0, 0.4, 0.0]] * 10), 1: np.array([[2.0, 0.4, 1.0]] * 10)}
    boxes = {7: (np.array([2.0, 0.4, 1.1]), np.array([0.5, 0.8, 0.5])), 9: (np.zeros(3), np.ones(3))}
    truth = {0: 3, 1: 7}
    rows = ground_episodes(episodes, selections, members, {0: "chair", 1: "chair"}, PARAMS, boxes, truth)
    assert [r["goal_source"] for r in rows] == ["match", "none", "match"]
    assert [r["correct"] for r in rows] == [1, 0, 0]
    assert rows[0]["true_instances"] == "1" and math.isclose(rows[0]["goal_error_m"], 0.1)
    assert math.isnan(rows[1]["center_x"]) and rows[1]["instance"] == -1
    write_goals(tmp_path / "goals.csv", rows)
    table = read_goals(tmp_path / "goals.csv")
    assert "correct" not in table.columns and list(table["episode_id"]) == ["0", "1", "2"]
    oracle = ground_episodes(episodes, selections, members, {}, GroundingParams("oracle_goal", 0.1, 5, 2.0, 2), boxes, truth)
    assert [r["goal_source"] for r in oracle] == ["oracle_goal"] * 3
    np.testing.assert_allclose([oracle[1][f"box_max_{a}"] for a in "xyz"], [0.5, 0.5, 0.5])
    assert oracle_goal(np.zeros(3), np.full(3, 2.0)).box_min.tolist() == [-1.0, -1.0, -1.0]
    with pytest.raises(ValueError, match="episode 3"):
        ground_episodes([_Episode("3", "7")], selections, members, {}, PARAMS)
    # The verifying agent's fallbacks: the ranking's first grounding.candidates instances, grounded alike.
    candidates = ground_candidates(episodes, selections, members, {0: "chair", 1: "chair"}, PARAMS)
    assert [(r["episode_id"], r["rank"], r["instance"]) for r in candidates] == [("0", 0, 1), ("0", 1, 0), ("2", 0, 0), ("2", 1, 1)]
    assert candidates[0]["center_x"] == rows[0]["center_x"] and candidates[2]["center_x"] == rows[2]["center_x"]
    write_candidates(tmp_path / "goal_candidates.csv", candidates)
    ranked = read_candidates_table(tmp_path / "goal_candidates.csv")
    assert [g.instance for g in ranked[("SceneA", "0")]] == ["1", "0"] and ("SceneA", "1") not in ranked
    oracle_rows = ground_candidates(episodes, selections, members, {}, GroundingParams("oracle_goal", 0.1, 5, 2.0, 2), boxes)
    assert [(r["rank"], r["goal_source"]) for r in oracle_rows] == [(0, "oracle_goal")] * 3
    bad = selections.assign(ranking=["0;1", "", "0;1"])  # episode 0 selected 1, but its ranking starts with 0
    with pytest.raises(ValueError, match="does not start with the selected instance 1"):
        ground_candidates(episodes, bad, members, {}, PARAMS)


# -- metrics --------------------------------------------------------------------------------------------------------
def _episodes(success, scene="S"):
    n = len(success)
    return pd.DataFrame({"scene": [scene] * n, "episode_id": [str(i) for i in range(n)], "success": success,
                         "spl": np.asarray(success, float) * 0.8, "soft_spl": 0.5, "distance_to_goal": 0.05,
                         "success_object_1m": success, "num_steps": 100, "collisions": 0})


def test_bootstrap_interval_is_deterministic_and_covers_the_mean():
    values = np.r_[np.ones(42), np.zeros(18)]  # 0.7 on 60 episodes: the issue's +-0.11
    low, high = bootstrap_interval(values, seed=0, resamples=4000)
    assert (low, high) == bootstrap_interval(values, seed=0, resamples=4000)
    assert low < 0.7 < high and 0.18 < high - low < 0.26
    assert all(math.isnan(v) for v in bootstrap_interval(np.array([np.nan]), 0, 10))


def test_mcnemar_and_paired_difference():
    assert mcnemar_exact(0, 0) == 1.0
    assert math.isclose(mcnemar_exact(0, 5), 2 / 32)  # all five discordant pairs one way
    assert math.isclose(mcnemar_exact(3, 3), 1.0)
    a = _episodes([1, 1, 1, 1, 0, 1, 1, 1])
    b = _episodes([1, 0, 0, 1, 0, 1, 0, 1])
    d = paired_difference(a, b, "success", seed=0, resamples=1000)
    assert d["paired_episodes"] == 8 and math.isclose(d["difference"], 3 / 8) and math.isclose(d["mcnemar_p"], 0.25)
    assert d["ci_low"] <= d["difference"] <= d["ci_high"]


def test_metrics_cli_summarises_with_localization(tmp_path):
    _episodes([1, 0, 1, 1]).to_csv(tmp_path / "episodes.csv", index=False)
    pd.DataFrame({"scene": "S", "episode_id": ["0", "1", "2", "3"], "correct": [1, 0, 1, 0], "goal_error_m": [0.1, 3, 0.2, 2],
                  "goal_source": ["match", "match", "match", "none"]}).to_csv(tmp_path / "goals.csv", index=False)
    out = tmp_path / "metrics.csv"
    assert metrics_main(["--episodes", str(tmp_path / "episodes.csv"), "--goals", str(tmp_path / "goals.csv"),
                         "--variant", "full", "--out", str(out), "--resamples", "200"]) == 0
    row = pd.read_csv(out).iloc[0]
    assert row["variant"] == "full" and row["episodes"] == 4 and math.isclose(row["success"], 0.75)
    assert math.isclose(row["match_success"], 0.5) and row["success_ci_low"] <= 0.75 <= row["success_ci_high"]
    assert summarise_metrics(_episodes([]), "x", 0, 10)["episodes"] == 0
    assert metrics_main(["--episodes", str(tmp_path / "missing.csv"), "--variant", "v", "--out", str(tmp_path / "m.csv")]) == 2
