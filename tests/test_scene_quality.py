"""The per-scene exploration and map quality table (steps.evaluation.scene_quality) on real-format
files: the stages' JSON reports, a map_quality.csv and Snakemake benchmark files."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from steps.evaluation.scene_quality import Bounds, main, scene_quality_table

QUALITY = """set,frame,step,psnr,psnr_full,ssim,ssim_full,depth_l1,semantic_accuracy,label_agreement,goal_iou,coverage
train,0,0,40.0,40.0,0.99,0.99,0.001,1.0,1.0,nan,1.0
heldout,4,8,26.0,26.0,0.80,0.80,0.02,1.0,1.0,nan,1.0
heldout,12,31,24.0,23.0,0.90,0.86,0.04,1.0,1.0,nan,1.0
heldout_mean,,,25.0,24.5,0.85,0.83,0.03,1.0,1.0,nan,1.0
"""


def _scene(root, split, scene, coverage, psnr_offset=0.0, seconds=None):
    folder = root / "results" / split / scene
    (folder / "default").mkdir(parents=True)
    (folder / "exploration_stats.json").write_text(json.dumps(
        {"steps": 400, "frames_kept": 150, "collisions": 3, "finished_reason": "no reachable frontier"}))
    (folder / "exploration_coverage.json").write_text(json.dumps({"coverage_navigable": coverage, "navigable_m2": 80.0}))
    quality = pd.read_csv(pd.io.common.StringIO(QUALITY))
    quality.loc[quality["set"] == "heldout", "psnr"] += psnr_offset
    quality.to_csv(folder / "default" / "map_quality.csv", index=False)
    for stage, s in (seconds or {}).items():
        path = root / "benchmarks" / stage / split / f"{scene}.tsv"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(f"s\th:m:s\tmax_rss\n{s}\t0:00:10\t100\n")


def test_rows_bounds_and_markdown(tmp_path):
    _scene(tmp_path, "sweep", "AAAAAAAAAAA", 0.97, seconds={"world_scene": 9.5, "explore": 80.0, "mapping": 300.0})
    _scene(tmp_path, "sweep", "BBBBBBBBBBB", 0.90)  # coverage too low
    _scene(tmp_path, "sweep", "CCCCCCCCCCC", 0.99, psnr_offset=-2.0)  # PSNR 23 dB: too low
    table = scene_quality_table(tmp_path / "results", tmp_path / "benchmarks", "sweep",
                                ["AAAAAAAAAAA", "BBBBBBBBBBB", "CCCCCCCCCCC"], Bounds())
    assert table["psnr_db"].tolist() == pytest.approx([25.0, 25.0, 23.0])  # held-out rows only
    assert table["depth_l1_cm"].iloc[0] == pytest.approx(3.0)
    assert table["meets"].tolist() == [True, False, False]
    assert table.loc[0, ["world_s", "explore_s", "mapping_s"]].tolist() == [9.5, 80.0, 300.0]
    assert table["mapping_s"].isna().tolist() == [False, True, True]
    out = tmp_path / "tables"
    assert main(["--split", "sweep", "--scenes", "AAAAAAAAAAA", "BBBBBBBBBBB", "--results", str(tmp_path / "results"),
                 "--benchmarks", str(tmp_path / "benchmarks"), "--csv", str(out / "q.csv"),
                 "--markdown", str(out / "q.md")]) == 0
    assert "1 of 2 scenes have coverage >= 0.95" in (out / "q.md").read_text()
    assert len(pd.read_csv(out / "q.csv")) == 2


def test_a_missing_report_names_the_file(tmp_path, capsys):
    _scene(tmp_path, "sweep", "AAAAAAAAAAA", 0.97)
    (tmp_path / "results/sweep/AAAAAAAAAAA/default/map_quality.csv").unlink()
    assert main(["--split", "sweep", "--scenes", "AAAAAAAAAAA", "--results", str(tmp_path / "results"),
                 "--csv", str(tmp_path / "q.csv")]) == 2
    assert "AAAAAAAAAAA/default/map_quality.csv: missing" in capsys.readouterr().err
    assert not (tmp_path / "q.csv").exists()
