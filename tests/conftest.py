"""Shared fixtures: the tiny world, built once per test session by a real Snakemake run."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from steps import config as cfg
from steps.world.files import ScenePaths

REPO = Path(__file__).resolve().parents[1]
TINY_CONFIG = REPO / "config" / "tiny.yaml"
# The real IIN v3 val_mini episodes (MIT), vendored with their licence: data/reference/.../README.md.
FIXTURE_DATASET = REPO / "data" / "reference" / "iin_hm3d_v3_val_mini"


def snakemake(workdir: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    """Run the repository's workflow with ``workdir`` as its working directory."""
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env.setdefault("OMP_WAIT_POLICY", "passive")
    command = [sys.executable, "-m", "snakemake", "--snakefile", str(REPO / "Snakefile"), "--directory", str(workdir), *args]
    result = subprocess.run(command, capture_output=True, text=True, env=env)
    if check and result.returncode != 0:
        raise AssertionError(f"snakemake {' '.join(args)} failed ({result.returncode}):\n{result.stdout[-4000:]}\n{result.stderr[-4000:]}")
    return result


@dataclass
class TinyWorld:
    root: Path  # the Snakemake working directory
    config: dict
    split: str
    scene: str
    scene_paths: ScenePaths
    episodes_root: Path  # holds {split}/{split}.json.gz and {split}/content/
    figures: Path


@pytest.fixture(scope="session")
def tiny_config() -> dict:
    return cfg.load(cfg.DEFAULT_CONFIG_PATH, [TINY_CONFIG])


@pytest.fixture(scope="session")
def tiny_world(tmp_path_factory, tiny_config) -> TinyWorld:
    root = tmp_path_factory.mktemp("tiny_world")
    split = "val"
    scene = cfg.scene_names(tiny_config, split)[0]
    dataset = tiny_config["world"]["scene_dataset"]
    targets = [
        f"results/world/episodes/{split}/{split}.json.gz",
        f"results/world/figures/{split}/{scene}.topdown.png",
        f"results/world/figures/{split}/{scene}.goals.png",
    ]
    snakemake(root, *targets, "--cores", "2", "--configfile", str(TINY_CONFIG))
    return TinyWorld(
        root=root,
        config=tiny_config,
        split=split,
        scene=scene,
        scene_paths=ScenePaths(root / "results/world/scene_datasets" / dataset / split / scene, scene),
        episodes_root=root / "results/world/episodes",
        figures=root / "results/world/figures" / split,
    )


@pytest.fixture(scope="session")
def tiny_exploration(tiny_world) -> Path:
    """The tiny world's exploration results folder (observations.h5, exploration map, stats and
    ground-truth coverage), built by the workflow once per session."""
    target = f"results/{tiny_world.split}/{tiny_world.scene}"
    snakemake(tiny_world.root, f"{target}/observations.h5", f"{target}/exploration_coverage.json", "--cores", "2",
              "--configfile", str(TINY_CONFIG))
    return tiny_world.root / target


@pytest.fixture(scope="session")
def tiny_map_rule(tiny_exploration, tiny_world) -> Path:
    """The tiny world's default Semantic Gaussian map folder, built by the workflow's mapping rule
    (config/tiny.yaml's mapping block keeps it to about half a minute)."""
    target = f"results/{tiny_world.split}/{tiny_world.scene}/default"
    snakemake(tiny_world.root, f"{target}/gaussians.pt", "--cores", "2", "--configfile", str(TINY_CONFIG))
    return tiny_world.root / target


def planned_jobs(output: str) -> dict[str, int]:
    """``rule -> count`` from the (first) "Job stats" table of a Snakemake dry run (``total`` left out)."""
    counts: dict[str, int] = {}
    lines = output.splitlines()
    for i, line in enumerate(lines):
        if line.strip() == "Job stats:":
            for row in lines[i + 3:]:
                parts = row.split()
                if len(parts) != 2 or not parts[1].isdigit():
                    break
                if parts[0] != "total":
                    counts[parts[0]] = int(parts[1])
            break  # a dry run prints the table twice
    return counts


def gradcheck_rasterizer(backend: str, n_classes: int) -> bool:
    """torch.autograd.gradcheck of ``rasterize`` on a tiny float64 scene (8 Gaussians, 10 x 8
    pixels), every output against every raw parameter, for one backend."""
    import torch

    from steps.raster import rasterize
    from steps.raster.scenes import pinhole_camera, random_scene

    scene = random_scene(8, n_classes=n_classes, seed=3, width=10, radius_px_range=(1.0, 3.0),
                         dtype=torch.float64)
    cam = pinhole_camera(10, 8, dtype=torch.float64)
    weights = torch.randn(8, 10, 3 + 1 + 1 + n_classes, generator=torch.Generator().manual_seed(0),
                          dtype=torch.float64)

    def f(means, log_radii, logits, colours, sem):
        out = rasterize(means, log_radii, logits, colours, cam, sem, backend=backend)
        stacked = torch.cat([out.colour, out.depth[..., None], out.silhouette[..., None],
                             out.semantics], -1)
        return (stacked * weights).sum(dim=(0, 1))

    inputs = tuple(t.detach().clone().requires_grad_() for t in
                   (scene.means, scene.log_radii, scene.logit_opacities, scene.colours,
                    scene.semantic_logits))
    return torch.autograd.gradcheck(f, inputs, eps=1e-6, atol=1e-6, rtol=1e-4)
