"""Scaling out: the SLURM and local profiles, the rules' portable resources, the HM3D configuration
(on a fake habitat data folder holding the real IIN v3 val_mini episode files), floors, devices and
the depth alignment of the habitat backend. No cluster and no habitat-sim: the dry runs plan jobs
only (Snakemake's dry run never calls sbatch) and habitat-sim is mocked nowhere here: its adapter's
depth path is tested as the pure function it calls; the adapter tests with a fake habitat_sim module
are tests/test_sim_habitat.py's.
"""

from __future__ import annotations

import gzip
import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from steps import config as cfg
from steps.datasets.floors import floor_labels, main as floors_main, split_floors
from steps.datasets.iin import read_scene_episodes
from tests.conftest import FIXTURE_DATASET, REPO, planned_jobs, snakemake

SLURM_PROFILE = REPO / "config" / "profiles" / "slurm"
LOCAL_PROFILE = REPO / "config" / "profiles" / "local"
HM3D_CONFIG = REPO / "config" / "hm3d.yaml"
GPU_RULES = {"mapping", "render_instances", "render_features", "goal_features", "match_goals"}


def job_blocks(output: str) -> list[dict]:
    """Every job a dry run prints: rule, wildcards and resources (as a dict)."""
    jobs = []
    for block in re.split(r"\n(?=(?:local)?rule \w+:\n)", output):
        head = re.match(r"(?:local)?rule (\w+):\n", block)
        if not head:
            continue
        resources = re.search(r"^\s+resources: (.*)$", block, re.M)
        wildcards = re.search(r"^\s+wildcards: (.*)$", block, re.M)
        jobs.append({
            "rule": head.group(1),
            "resources": dict(kv.split("=", 1) for kv in resources.group(1).split(", ")) if resources else {},
            "wildcards": dict(kv.split("=", 1) for kv in wildcards.group(1).split(", ")) if wildcards else {},
        })
    return jobs


def fake_habitat_data(root: Path) -> Path:
    """A standard habitat data folder's episode part: IIN v3 val = the real val_mini files (two HM3D
    scenes, both with two floors). The scenes themselves are not needed to plan."""
    split = root / "data" / "datasets" / "instance_imagenav" / "hm3d" / "v3" / "val"
    (split / "content").mkdir(parents=True)
    for content in sorted((FIXTURE_DATASET / "val_mini" / "content").glob("*.json.gz")):
        shutil.copy(content, split / "content" / content.name)
    shutil.copy(FIXTURE_DATASET / "val_mini" / "val_mini.json.gz", split / "val.json.gz")
    return root


# ----------------------------------------------------------------------------- profiles


def test_profiles_are_snakemake_9_profile_folders():
    slurm = yaml.safe_load((SLURM_PROFILE / "config.yaml").read_text())
    assert slurm["executor"] == "slurm" and slurm["retries"] >= 1
    assert "attempt" in str(slurm["default-resources"]["mem_mb"])
    local = yaml.safe_load((LOCAL_PROFILE / "config.yaml").read_text())
    assert local["cores"] >= 1 and {"mem_mb", "gpu"} <= set(local["resources"])
    assert "snakemake-executor-plugin-slurm" in (REPO / "pyproject.toml").read_text()


def test_slurm_dry_run_plans_the_default_with_the_rules_resources(tmp_path):
    result = snakemake(tmp_path, "-n", "--profile", str(SLURM_PROFILE))
    out = result.stdout + result.stderr
    plain = planned_jobs(snakemake(tmp_path, "-n").stdout)
    assert planned_jobs(out) == plain  # the profile changes where jobs run, not which
    jobs = job_blocks(out)
    mapping = [j for j in jobs if j["rule"] == "mapping"]
    assert len(mapping) == cfg.load()["world"]["splits"]["val"]["scenes"]
    for job in mapping:
        assert job["resources"]["mem_mb"] == "6000" and job["resources"]["runtime"] == "240"  # set-resources wins
        assert job["resources"]["gpu"] == "1"  # mapping.device auto
    for job in jobs:
        if job["rule"] in GPU_RULES:
            assert job["resources"].get("gpu") == "1", job
        if job["rule"] in ("world_scene", "explore", "instances", "navmap", "ground_goals"):
            assert job["resources"].get("gpu", "0") == "0", job  # builtin backend: no GPU
        if job["rule"] == "world_episodes":
            assert job["resources"]["mem_mb"] == "3000" and job["resources"]["runtime"] == "90"
        if job["rule"] == "world_stats":
            assert job["resources"]["mem_mb"] == "2000"  # the profile's default (2000 * attempt, attempt 1)


def test_cpu_devices_ask_for_no_gpu(tmp_path):
    overlay = tmp_path / "cpu.yaml"
    overlay.write_text(yaml.safe_dump({"mapping": {"device": "cpu"}, "renders": {"device": "cpu"},
                                       "matching": {"device": "cpu"}}))
    out = snakemake(tmp_path, "-n", "--configfile", str(overlay)).stdout
    jobs = [j for j in job_blocks(out) if j["rule"] in GPU_RULES]
    assert jobs and all(j["resources"].get("gpu") == "0" for j in jobs)


def test_light_rules_are_local_and_heavy_rules_are_not(tmp_path):
    from snakemake.api import SnakemakeApi
    from snakemake.settings.types import OutputSettings, ResourceSettings

    # Snakemake's API has no public accessor for localrules: _workflow._localrules is its own set.
    with SnakemakeApi(OutputSettings(quiet={"all"})) as api:
        workflow = api.workflow(resource_settings=ResourceSettings(), snakefile=REPO / "Snakefile", workdir=tmp_path)
        local = set(workflow._workflow._localrules)
        rules = {r.name: r for r in workflow._workflow.rules}
    assert {"all", "metrics", "variant_metrics", "tables", "scene_quality", "classifier_report", "world_index",
            "floor_episodes", "episodes_index"} <= local
    assert not local & (GPU_RULES | {"explore", "navigate", "train_classifier", "world_scene"})
    for name in GPU_RULES | {"explore", "navigate", "train_classifier"}:
        assert {"mem_mb", "runtime"} <= set(rules[name].resources), name


# ----------------------------------------------------------------------------- HM3D


@pytest.fixture
def hm3d_root(tmp_path) -> Path:
    return fake_habitat_data(tmp_path / "work")


def test_hm3d_config_is_valid_and_has_the_benchmarks_sensors():
    config = cfg.load(cfg.DEFAULT_CONFIG_PATH, [HM3D_CONFIG])
    sim = config["simulator"]
    assert sim["backend"] == "habitat_sim" and sim["turn_angle"] == 25.0
    assert (sim["sensor"]["width"], sim["sensor"]["height"], sim["sensor"]["hfov"], sim["sensor"]["depth_hfov"]) == (480, 640, 42.0, 58.0)
    assert config["dataset"]["episodes_dir"] == "data/datasets/instance_imagenav/hm3d/v3"
    assert "depth_hfov" not in cfg.load()["simulator"]["sensor"]  # the embedded default's job configs are unchanged


def test_hm3d_dry_run_plans_every_floor_with_gpus(hm3d_root):
    result = snakemake(hm3d_root, "-n", "--profile", str(SLURM_PROFILE), "--configfile", str(HM3D_CONFIG))
    out = result.stdout + result.stderr
    jobs = planned_jobs(out)
    units = {"TEEsavR23oF_f0", "TEEsavR23oF_f1", "wcojb4TFT35_f0", "wcojb4TFT35_f1"}  # both scenes have two floors
    for rule in ("floor_episodes", "explore", "goal_images", "mapping", "instances", "render_instances",
                 "render_features", "goal_features", "match_goals", "ground_goals", "navmap", "navigate"):
        assert jobs.get(rule) == len(units), (rule, jobs)
    assert jobs["episodes_index"] == 1 and jobs["metrics"] == 1
    for rule in ("world_episodes", "explore_coverage", "world_stats"):  # the synthetic val world is not planned
        assert rule not in jobs, rule
    assert jobs["world_scene"] == cfg.load()["world"]["splits"]["train"]["scenes"]  # the classifier's train split
    blocks = job_blocks(out)
    assert {b["wildcards"]["scene"] for b in blocks if b["rule"] == "mapping"} == units
    for b in blocks:
        if b["rule"] in GPU_RULES | {"explore", "goal_images", "navigate"}:
            assert b["resources"].get("gpu") == "1", b  # habitat-sim renders on the GPU; torch stages auto
    explore = re.findall(r"python -m steps.explore --episodes (\S+) .*--scene-dir (\S+)", out)
    assert sorted(e[0] for e in explore) == sorted(f"results/episodes/val/content/{u}.json.gz" for u in units)
    assert {e[1] for e in explore} == {"data/scene_datasets"}
    assert '"depth_hfov":58.0' in out and '"turn_angle":25.0' in out


def test_hm3d_without_its_data_folder_names_the_key(tmp_path):
    result = snakemake(tmp_path, "-n", "--configfile", str(HM3D_CONFIG), check=False)
    assert result.returncode != 0
    assert "dataset.episodes_dir" in result.stdout + result.stderr


# ----------------------------------------------------------------------------- floors


def test_floor_labels_split_at_gaps_above_the_threshold():
    heights = np.array([0.1, 3.1, 0.15, 3.2, 6.5, 0.0])
    assert floor_labels(heights, 1.0).tolist() == [0, 1, 0, 1, 2, 0]
    assert floor_labels(heights, 4.0).tolist() == [0, 0, 0, 0, 0, 0]
    assert floor_labels(np.array([0.0, 0.9, 1.8]), 1.0).tolist() == [0, 0, 0]  # steps under the gap chain


def test_real_scene_splits_into_floors_with_their_goals(tmp_path):
    path = FIXTURE_DATASET / "val_mini" / "content" / "TEEsavR23oF.json.gz"
    content = read_scene_episodes(path)
    units = split_floors(content, "TEEsavR23oF", 1.0)
    assert list(units) == ["TEEsavR23oF_f0", "TEEsavR23oF_f1"]
    assert sum(len(u.episodes) for u in units.values()) == len(content.episodes)
    for unit in units.values():
        ys = [e.start_position[1] for e in unit.episodes]
        assert max(ys) - min(ys) < 1.0
        assert {e.goal_key for e in unit.episodes} == set(unit.goals)
    lower = max(e.start_position[1] for e in units["TEEsavR23oF_f0"].episodes)
    assert min(e.start_position[1] for e in units["TEEsavR23oF_f1"].episodes) - lower > 1.0
    assert list(split_floors(content, "TEEsavR23oF", 10.0)) == ["TEEsavR23oF"]  # one floor keeps the SceneID
    out = tmp_path / "f1.json.gz"
    assert floors_main(["--content", str(path), "--unit", "TEEsavR23oF_f1", "--gap", "1.0", "--out", str(out)]) == 0
    written = json.loads(gzip.open(out).read())
    assert len(written["episodes"]) == len(units["TEEsavR23oF_f1"].episodes)
    assert floors_main(["--content", str(path), "--unit", "TEEsavR23oF_f7", "--gap", "1.0", "--out", str(out)]) == 2


# ----------------------------------------------------------------------------- devices and depth


def test_devices_resolve_and_name_their_key(monkeypatch):
    import torch

    from steps.device import resolve_device
    from steps.matching.params import ParamsError, matching_device

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    assert resolve_device("auto", "matching.device").type == "cpu"
    with pytest.raises(ValueError, match="'matching.device' is 'cuda'"):
        resolve_device("cuda", "matching.device")
    with pytest.raises(ParamsError, match="matching.device"):
        matching_device({"matching": {"features": {}}})
    config = cfg.load()
    assert config["matching"]["device"] == "auto" and config["classifier"]["train"]["device"] == "cpu"


def _plane_depth(w: int, h: int, hfov: float) -> np.ndarray:
    """Planar depth of the plane z = 2 + 0.5 x (camera frame) seen by a centred pinhole camera."""
    f = 0.5 * w / math.tan(math.radians(hfov) / 2)
    u = (np.arange(w) + 0.5 - 0.5 * w) / f  # x / z per column
    z = 2.0 / (1.0 - 0.5 * u)  # z = 2 + 0.5 x with x = u z
    return np.tile(z[None, :], (h, 1)).astype(np.float32)


def test_wide_depth_is_aligned_to_the_rgb_camera():
    from steps.sim.habitat import align_depth

    w, h = 480, 640
    wide = _plane_depth(w, h, 58.0)
    aligned = align_depth(wide, 58.0, 42.0)
    truth = _plane_depth(w, h, 42.0)
    # nearest depth pixel: within half a depth pixel's change of the plane's depth
    assert np.abs(aligned - truth).max() < np.abs(np.diff(wide[0])).max()
    assert np.abs(wide - truth).max() > 0.1  # unaligned, the images disagree
    assert align_depth(truth, 42.0, 42.0).tolist() == truth.tolist()
    narrow = align_depth(truth, 42.0, 58.0)  # a narrower depth camera leaves the border without depth
    assert narrow[:, 0].max() == 0.0 and narrow[h // 2, w // 2] > 0
