"""The Snakemake workflow itself: lint, dry runs, config errors, caching and failed jobs."""

from __future__ import annotations

import subprocess
import sys

import yaml

from steps import config as cfg
from steps import stages
from tests.conftest import REPO, TINY_CONFIG, planned_jobs, snakemake


def test_lint_is_clean(tmp_path):
    result = snakemake(tmp_path, "--lint", check=False)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Lints for" not in result.stdout + result.stderr


def test_dry_run_plans_the_world(tmp_path):
    result = snakemake(tmp_path, "-n")
    config = cfg.load()
    scenes = sum(s["scenes"] for s in config["world"]["splits"].values())
    out = result.stdout + result.stderr
    jobs = planned_jobs(out)
    for rule, count in (("world_scene", scenes), ("world_episodes", scenes), ("world_index", len(config["world"]["splits"]))):
        assert jobs.get(rule) == count, (rule, jobs, out[-2000:])
    assert jobs.get("world_stats") == 1  # the world statistics beside the real val_mini are part of the default target
    assert "data/reference/iin_hm3d_v3_val_mini/val_mini/val_mini.json.gz" in out
    assert (jobs["mapping"] == jobs["instances"] == jobs["explore"] == jobs["explore_coverage"]
            == config["world"]["splits"]["val"]["scenes"])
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


# ----------------------------------------------------------------------------- caching by the stage graph

def _overlay(tmp_path, patch) -> str:
    path = tmp_path / "overlay.yaml"
    path.write_text(yaml.safe_dump(patch))
    return str(path)


def test_adding_a_scene_plans_only_that_scene_and_the_index(tiny_world, tmp_path):
    tiny = cfg.load(cfg.DEFAULT_CONFIG_PATH, [TINY_CONFIG])
    val = tiny["world"]["splits"]["val"]
    overlay = _overlay(tmp_path, {"world": {"splits": {"val": {**val, "scenes": val["scenes"] + 1}}}})
    target = f"results/world/episodes/{tiny_world.split}/{tiny_world.split}.json.gz"
    result = snakemake(tiny_world.root, target, "-n", "--configfile", str(TINY_CONFIG), overlay)
    out = result.stdout + result.stderr
    assert planned_jobs(out) == {"world_scene": 1, "world_episodes": 1, "world_index": 1}, out[-3000:]
    grown = cfg.merge(tiny, {"world": {"splits": {"val": {**val, "scenes": val["scenes"] + 1}}}})
    assert f"scene={cfg.scene_names(grown, 'val')[-1]}" in out and f"scene={tiny_world.scene}" not in out


def test_changing_mapping_plans_only_the_map(tiny_map_rule, tiny_world, tmp_path):
    overlay = _overlay(tmp_path, {"mapping": {"iterations": cfg.load(cfg.DEFAULT_CONFIG_PATH, [TINY_CONFIG])["mapping"]["iterations"] + 1}})
    target = f"results/{tiny_world.split}/{tiny_world.scene}/default/gaussians.pt"
    result = snakemake(tiny_world.root, target, "-n", "--configfile", str(TINY_CONFIG), overlay)
    assert planned_jobs(result.stdout + result.stderr) == {"mapping": 1}, result.stdout[-3000:]
    unchanged = snakemake(tiny_world.root, target, "-n", "--configfile", str(TINY_CONFIG))
    assert "Nothing to be done" in unchanged.stdout + unchanged.stderr


def test_a_mapping_variant_plans_only_its_own_map(tiny_map_rule, tiny_world, tmp_path):
    overlay = _overlay(tmp_path, {"variants": {"fast": {"mapping": {"iterations": 5}},
                                               "same": {"mapping": {"seed": 0}}}})
    scene_dir = f"results/{tiny_world.split}/{tiny_world.scene}"
    result = snakemake(tiny_world.root, f"{scene_dir}/fast/gaussians.pt", "-n", "--configfile", str(TINY_CONFIG), overlay)
    out = result.stdout + result.stderr
    assert planned_jobs(out) == {"mapping": 1}, out[-3000:]
    assert f"{scene_dir}/fast/gaussians.pt" in out
    # A variant that leaves the mapping section as it is shares the default map: nothing to do.
    tiny = cfg.merge(cfg.load(cfg.DEFAULT_CONFIG_PATH, [TINY_CONFIG]), yaml.safe_load(open(overlay)))
    assert stages.stage_variant(tiny, "same", "mapping") == cfg.BASE_VARIANT
    assert stages.stage_variant(tiny, "fast", "mapping") == "fast"


def test_an_instances_variant_reuses_the_default_map(tiny_map_rule, tiny_world, tmp_path):
    overlay = _overlay(tmp_path, {"variants": {"wide": {"instances": {"eps": 0.3}},
                                               "fast": {"mapping": {"iterations": 5}}}})
    scene_dir = f"results/{tiny_world.split}/{tiny_world.scene}"
    result = snakemake(tiny_world.root, f"{scene_dir}/wide/instances.h5", "-n", "--configfile", str(TINY_CONFIG), overlay)
    out = result.stdout + result.stderr
    assert planned_jobs(out) == {"instances": 1}, out[-3000:]
    assert f"{scene_dir}/default/gaussians.pt" in out  # the variant's input is the shared map
    # A mapping variant's instances are its own, from its own map.
    result = snakemake(tiny_world.root, f"{scene_dir}/fast/instances.h5", "-n", "--configfile", str(TINY_CONFIG), overlay)
    assert planned_jobs(result.stdout + result.stderr) == {"mapping": 1, "instances": 1}
