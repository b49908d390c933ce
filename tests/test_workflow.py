"""The Snakemake workflow itself: lint, dry runs, config errors, caching and failed jobs."""

from __future__ import annotations

import subprocess
import sys

import yaml

from steps import config as cfg
from tests.conftest import REPO, TINY_CONFIG, snakemake


def test_lint_is_clean(tmp_path):
    result = snakemake(tmp_path, "--lint", check=False)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Lints for" not in result.stdout + result.stderr


def test_dry_run_plans_the_world(tmp_path):
    result = snakemake(tmp_path, "-n")
    config = cfg.load()
    scenes = sum(s["scenes"] for s in config["world"]["splits"].values())
    out = result.stdout + result.stderr
    for rule, count in (("generate_scene", scenes), ("generate_episodes", scenes), ("index_episodes", len(config["world"]["splits"]))):
        assert any(line.split() == [rule, str(count)] for line in out.splitlines()), (rule, out[-2000:])
    for name in cfg.scene_names(config, "val"):
        assert f"results/world/scene_datasets/synthetic_v1/val/{name}/{name}.glb" in out


def _bad_config(tmp_path, patch) -> str:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(patch))
    result = snakemake(tmp_path, "-n", "--configfile", str(path), check=False)
    assert result.returncode != 0
    assert "rule " not in result.stdout  # failed before planning any job
    return result.stdout + result.stderr


def test_unknown_key_fails_before_any_job(tmp_path):
    out = _bad_config(tmp_path, {"world": {"scene": {"wall_heigth": 3.0}}})
    assert "wall_heigth" in out


def test_wrong_type_fails_with_the_key(tmp_path):
    out = _bad_config(tmp_path, {"world": {"navgrid": {"cell": "fine"}}})
    assert "cell" in out and "fine" in out


def test_bad_variant_fails_with_the_key(tmp_path):
    out = _bad_config(tmp_path, {"variants": {"wide": {"navigaton": {"classifier": "random"}}}})
    assert "variant 'wide'" in out and "navigaton" in out
    out = _bad_config(tmp_path, {"variants": {"bigger": {"world": {"scene": {"rooms": [6, 7]}}}}})
    assert "variants.bigger" in out


def test_finished_world_is_cached(tiny_world):
    target = f"results/world/episodes/{tiny_world.split}/{tiny_world.split}.json.gz"
    result = snakemake(tiny_world.root, target, "-n", "--configfile", str(TINY_CONFIG))
    assert "Nothing to be done" in result.stdout + result.stderr


def test_failed_stage_leaves_no_output(tmp_path, tiny_world):
    """A stage that fails (here: a scene directory without its files) writes nothing."""
    out = tmp_path / "content" / "x.json.gz"
    result = subprocess.run(
        [sys.executable, "-m", "steps.world", "episodes", "--split", "val", "--scene", tiny_world.scene,
         "--scene-dir", str(tmp_path / "missing"), "--out", str(out), "--topdown", str(tmp_path / "t.png"),
         "--goal-sheet", str(tmp_path / "g.png"), "--configfile", str(REPO / "config/config.yaml"), str(TINY_CONFIG)],
        capture_output=True, text=True,
    )
    assert result.returncode != 0
    assert "missing" in result.stderr
    assert not out.exists() and not list(tmp_path.rglob("*.png"))
