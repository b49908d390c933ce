"""Semantic Gaussian construction on the tiny world's exploration (a real Snakemake-built store)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from steps.mapping.checkpoint import load_checkpoint
from steps.mapping.construct import View
from steps.mapping.frames import load_frames
from steps import config as cfg
from steps.mapping.params import mapping_params
from steps.mapping.ply import read_ply
from steps.mapping.quality import read_table, render_frame
from steps.mapping.run import Outputs, build_map
from steps.mapping.segmentation import CLASSES, GTSegmenter
from steps.raster import RasterSettings

# Small enough for the test budget (60 x 80 pixels, few steps); the thresholds below hold with margin.
TEST_MAPPING = {"downsample": 8, "iterations": 20, "first_iterations": 40, "final_iterations": 200,
                "holdout_min_coverage": 0.9,
                "window_size": 5, "eval_train_frames": 8, "figure_frames": 2}


@pytest.fixture(scope="module")
def tiny_map(tiny_exploration, tiny_world, tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny_map")
    params = mapping_params(cfg.validate({"mapping": TEST_MAPPING}))
    outputs = Outputs(out / "gaussians.pt", out / "gaussians.ply", out / "map_quality.csv",
                      out / "map_quality.png", out / "map_stats.json")
    stats = build_map(tiny_exploration / "observations.h5",
                      params, outputs,
                      stage_config={"mapping": TEST_MAPPING}, master_seed=tiny_world.config["seed"],
                      progress=False)
    return outputs, stats, params


def test_fitted_map_re_renders_its_training_frames(tiny_map):
    outputs, stats, _ = tiny_map
    rows = read_table(outputs.quality_csv)
    train = [r for r in rows if r["set"] == "train"]
    summary = {r["set"]: r for r in rows if r["set"].endswith("_mean")}
    assert len(train) >= 4 and {"train_mean", "heldout_mean"} <= set(summary)
    assert float(summary["train_mean"]["psnr"]) > 24.0
    assert float(summary["train_mean"]["depth_l1"]) < 0.06
    assert float(summary["train_mean"]["coverage"]) > 0.97
    # label rendering agrees with the segmentation it was fitted to
    assert float(summary["train_mean"]["label_agreement"]) > 0.97
    assert stats["gaussians"] > 1000 and stats["keyframes"] > 5
    held = [r for r in rows if r["set"] == "heldout"]
    assert all(int(r["frame"]) not in stats_keyframes(outputs) for r in held)  # held out = never fitted
    assert outputs.quality_png.stat().st_size > 5_000
    assert json.loads(outputs.stats_json.read_text())["gaussians"] == stats["gaussians"]


def stats_keyframes(outputs) -> set[int]:
    return set(load_checkpoint(outputs.checkpoint).meta["frames"]["keyframes"])


def test_checkpoint_renders_without_the_construction_state(tiny_map, tiny_exploration, tiny_world):
    outputs, stats, params = tiny_map
    raw = torch.load(outputs.checkpoint, weights_only=True)
    assert raw["classes"] == list(CLASSES) and raw["config"]["mapping"] == TEST_MAPPING
    loaded = load_checkpoint(outputs.checkpoint)
    assert len(loaded) == stats["gaussians"]
    assert set(loaded.frame_index.unique().tolist()) <= set(loaded.meta["frames"]["keyframes"])
    assert loaded.labels.max() < len(CLASSES) and (loaded.labels > 0).any()  # some goal objects
    cam = loaded.meta["camera"]
    view = View(torch.tensor(cam["intrinsics"]), cam["width"], cam["height"])
    from steps.explore.store import ObservationReader

    with ObservationReader(tiny_exploration / "observations.h5") as reader:
        gt = GTSegmenter(reader.semantic_categories())
        index = loaded.meta["frames"]["keyframes"][len(loaded.meta["frames"]["keyframes"]) // 2]
        frame = load_frames(reader, [index], cam["downsample"], gt, gt, torch.device("cpu"))[index]
    render = render_frame(loaded.to_map().data, frame, view, RasterSettings(near=params.near))
    assert float((render.silhouette[frame.valid] > 0.5).float().mean()) > 0.95
    ply = read_ply(outputs.ply)
    np.testing.assert_allclose(ply.means, loaded.means.numpy(), rtol=1e-6)
    np.testing.assert_allclose(ply.colours, loaded.colours.numpy(), atol=1e-5)


def test_noisy_labels_still_render_mostly_right(tiny_exploration, tiny_world, tmp_path):
    """The noisy source fits too; rendered labels vs the ground truth stay well above chance."""
    overrides = {**TEST_MAPPING, "max_frames": 12, "final_iterations": 20, "eval_train_frames": 4,
                 "segmentation": {"source": "noisy"}}
    params = mapping_params(cfg.validate({"mapping": overrides}))
    assert params.segmentation.source == "noisy"
    out = Outputs(tmp_path / "g.pt", quality_csv=tmp_path / "q.csv")
    stats = build_map(tiny_exploration / "observations.h5",
                      params, out,
                      master_seed=tiny_world.config["seed"], progress=False)
    assert stats["train"]["semantic_accuracy"] > 0.9
    assert stats["train"]["label_agreement"] < 1.0 or stats["train"]["semantic_accuracy"] == 1.0


def test_snakemake_rule_builds_the_map(tiny_map_rule, tiny_world):
    """The rule of rules/mapping.smk, on its own: checkpoint, PLY, table, figure, log and benchmark."""
    root = tiny_world.root
    for name in ("gaussians.pt", "gaussians.ply", "map_quality.csv", "map_quality.png", "map_stats.json"):
        assert (tiny_map_rule / name).stat().st_size > 0
    assert list((root / "benchmarks/mapping").rglob("*.tsv")) and list((root / "logs/mapping").rglob("*.log"))
