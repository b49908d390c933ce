"""The main job end to end on the tiny config: results/val/metrics.csv from the cached tiny world and map,
then Snakemake dry runs that show what a variant or a changed setting recomputes (and what it reuses)."""

from __future__ import annotations

import math

import pandas as pd
import pytest
import yaml

from tests.conftest import TINY_CONFIG, planned_jobs, snakemake


@pytest.fixture(scope="module")
def main_job(tiny_map_rule, tiny_world):
    """The tiny world's working directory after ``snakemake results/val/metrics.csv``."""
    snakemake(tiny_world.root, "results/val/metrics.csv", "--cores", "2", "--configfile", str(TINY_CONFIG))
    return tiny_world.root


def _plan(root, *args) -> dict[str, int]:
    result = snakemake(root, "-n", *args, "--configfile", str(TINY_CONFIG))
    return planned_jobs(result.stdout + result.stderr)


def _plan_with(root, tmp_path, patch: dict, target: str = "results/val/metrics.csv") -> dict[str, int]:
    path = tmp_path / "patch.yaml"
    path.write_text(yaml.safe_dump(patch))
    result = snakemake(root, "-n", target, "--configfile", str(TINY_CONFIG), str(path))
    return planned_jobs(result.stdout + result.stderr)


def test_metrics_csv_holds_every_metric_in_range(main_job, tiny_world):
    row = pd.read_csv(main_job / "results/val/metrics.csv").iloc[0]
    assert row["variant"] == "default"
    assert row["episodes"] == tiny_world.config["world"]["splits"]["val"]["episodes_per_scene"]
    for name in ("success", "spl", "soft_spl", "success_object_1m", "match_success"):
        assert 0.0 <= row[name] <= 1.0, name
        assert row[f"{name}_ci_low"] <= row[name] <= row[f"{name}_ci_high"], name
    assert row["spl"] <= row["success"] + 1e-9 and row["distance_to_goal"] >= 0
    episodes = pd.read_csv(main_job / f"results/val/{tiny_world.scene}/default/episodes.csv")
    goals = pd.read_csv(main_job / f"results/val/{tiny_world.scene}/default/goals.csv")
    assert len(episodes) == len(goals) == row["episodes"]
    assert math.isclose(row["success"], episodes["success"].mean())


def test_the_main_job_is_cached(main_job):
    assert _plan(main_job, "results/val/metrics.csv") == {}


def test_a_variant_recomputes_only_what_it_changes(main_job):
    # no_nvs changes the renders: everything from them on, nothing before (map, instances, classifier).
    assert set(_plan(main_job, "results/val/no_nvs/metrics.csv")) == {
        "render_instances", "render_features", "match_goals", "ground_goals", "navigate", "variant_metrics"}
    # gt_goal changes only the grounding.
    assert set(_plan(main_job, "results/val/gt_goal/metrics.csv")) == {"ground_goals", "navigate", "variant_metrics"}
    # the random matcher reads no features.
    assert set(_plan(main_job, "results/val/no_match/metrics.csv")) == {
        "match_goals", "ground_goals", "navigate", "variant_metrics"}


def test_the_classifier_and_the_map_are_independent(main_job, tmp_path):
    # The default's candidates are every instance: a classifier setting touches nothing of its metrics.
    patch = {"classifier": {"train": {"epochs": 3}}}
    assert _plan_with(main_job, tmp_path, patch) == {}
    # With the classifier on (the classifier variant) it retrains the classifier and reruns matching on,
    # never the map or the instances.
    jobs = _plan_with(main_job, tmp_path, patch, "results/val/classifier/metrics.csv")
    assert {"train_classifier", "classify_goals", "match_goals"} <= set(jobs)
    assert not {"mapping", "instances", "render_instances", "render_features", "navmap"} & set(jobs)
    # A map setting reruns the map, instances and what follows, never the classifier.
    jobs = _plan_with(main_job, tmp_path, {"mapping": {"final_iterations": 150}})
    assert {"mapping", "instances", "render_instances", "navmap", "match_goals"} <= set(jobs)
    assert not {"classifier_views", "train_classifier", "classify_goals", "goal_images", "goal_features"} & set(jobs)
    # A matcher setting recomputes only the match tables and what follows.
    jobs = _plan_with(main_job, tmp_path, {"matching": {"rescore": {"top_k": 3}}})
    assert set(jobs) == {"match_goals", "ground_goals", "navigate", "metrics"}


def test_the_tables_fill_every_role_from_the_tiny_run(main_job, tiny_world, tmp_path):
    """``python -m steps.evaluation.tables`` on the tiny run's artifacts, with the default listed
    twice (as itself and as a second variant): every role's table gets its rows, the Success column
    is the episodes' mean, and a variant paired with itself differs by 0."""
    import json

    from steps.evaluation.tables import main as tables_main

    scene_dir = main_job / f"results/val/{tiny_world.scene}/default"
    files = {"episodes": [str(scene_dir / "episodes.csv")], "goals": [str(scene_dir / "goals.csv")]}
    manifest = {
        "split": "val", "labels": {"default": "GaussNav", "again": "GaussNav again"}, "reference": "default",
        "roles": {"main": ["default", "again"], "ablations": ["again"], "error_analysis": ["default"],
                  "nvs": ["default"], "classifier": {"with": "again", "without": "default"}},
        "navigation": {"default": files, "again": files}, "localization": {},
        "instances": {"default": [str(scene_dir / "instances_eval.csv")]},
        "map_quality": [str(scene_dir / "map_quality.csv")], "benchmarks": str(main_job / "benchmarks"),
    }
    assert tables_main(["--manifest-json", json.dumps(manifest), "--out-dir", str(tmp_path)]) == 0
    success = pd.read_csv(scene_dir / "episodes.csv")["success"].mean()
    main_table = pd.read_csv(tmp_path / "main_results.csv")
    assert main_table["variant"].tolist() == ["default", "again"]
    assert main_table["Success"].tolist() == pytest.approx([success, success], abs=5e-4)
    again = main_table.set_index("variant").loc["again"]
    assert again["Success diff. vs reference"] == pytest.approx(0.0)
    assert len(pd.read_csv(tmp_path / "ablations.csv")) == 1 and len(pd.read_csv(tmp_path / "error_analysis.csv")) == 1
    assert len(pd.read_csv(tmp_path / "classifier.csv")) == 4  # success and time, with and without
    assert "GaussNav again" in (tmp_path / "main_results.md").read_text()


def test_a_rebuilt_goals_file_reruns_navigation(main_job, tiny_world, tmp_path):
    """A goals.csv rebuilt with new content must rerun navigation even when the navigation job itself
    (its parameters, code, inputs' names) is unchanged and only the goals were built, as when a table
    target needs a variant's goals.csv but not its episodes. Snakemake decides this by the input being
    newer than the output and its checksum differing from the one recorded at the navigation run.
    The probe variant is this test's own, so the fixture's other artifacts stay as they are."""
    def patch(variant_overrides: dict, name: str):
        path = tmp_path / name
        path.write_text(yaml.safe_dump({"variants": {"cache_probe": variant_overrides}}))
        return str(path)

    oracle_goal = patch({"grounding": {"source": "oracle_goal"}}, "oracle_goal.yaml")
    oracle_match = patch({"matching": {"matcher": "oracle"}}, "oracle_match.yaml")
    goals = main_job / f"results/val/{tiny_world.scene}/cache_probe/goals.csv"
    snakemake(main_job, "results/val/cache_probe/metrics.csv", "--cores", "2", "--configfile", str(TINY_CONFIG), oracle_goal)
    before = goals.read_text()
    # Only the goals, with the true instance's box instead of the true object's box.
    snakemake(main_job, str(goals.relative_to(main_job)), "--cores", "2", "--configfile", str(TINY_CONFIG), oracle_match)
    assert goals.read_text() != before
    result = snakemake(main_job, "-n", "results/val/cache_probe/metrics.csv", "--configfile", str(TINY_CONFIG), oracle_match)
    output = result.stdout + result.stderr
    assert set(planned_jobs(output)) == {"navigate", "variant_metrics"}
    assert "Updated input files" in output and "goals.csv" in output
