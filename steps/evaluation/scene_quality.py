"""Exploration coverage and map quality per scene of a split: do the method's first two stages hold
on every scene? (Evaluation only: it reads the stages' own reports, nothing feeds back.)

    python -m steps.evaluation.scene_quality --split sweep --scenes A B ... --results results
        --benchmarks benchmarks --csv results/sweep/tables/scene_quality.csv
        [--markdown FILE.md] [--min-coverage 0.95] [--min-psnr 25]

Per scene: the navigable area and the share of it the kept frames saw
(``exploration_coverage.json``, built-in backend), why exploration ended, its steps, kept frames
and collisions (``exploration_stats.json``), the held-out views' mean PSNR, SSIM and depth L1 of
the default map (``default/map_quality.csv``) and the wall seconds of the world, exploration and
mapping jobs (Snakemake's benchmark files, blank when absent). The Markdown file ends with how many
scenes meet both bounds.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ..atomic import write_text
from ..cli import setup_logging

COLUMNS = ("scene", "navigable_m2", "coverage", "finished", "steps", "frames", "collisions",
           "psnr_db", "ssim", "depth_l1_cm", "world_s", "explore_s", "mapping_s", "meets")
SECONDS = {"world_s": "world_scene", "explore_s": "explore", "mapping_s": "mapping"}


@dataclass(frozen=True)
class Bounds:
    min_coverage: float = 0.95  # share of the navigable floor seen
    min_psnr: float = 25.0  # dB, held-out views' mean


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError as error:
        raise FileNotFoundError(f"{path}: missing (run the stage that writes it)") from error
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: not JSON ({error})") from error


def heldout_mean(path: Path) -> dict:
    """Mean PSNR, SSIM and depth L1 (cm) over a ``map_quality.csv``'s held-out frames."""
    try:
        frame = pd.read_csv(path)
    except FileNotFoundError as error:
        raise FileNotFoundError(f"{path}: missing (run the mapping stage)") from error
    missing = {"set", "psnr", "ssim", "depth_l1"} - set(frame.columns)
    if missing:
        raise ValueError(f"{path}: no column(s) {sorted(missing)}")
    held = frame[frame["set"] == "heldout"]
    if held.empty:
        raise ValueError(f"{path}: no held-out frame rows (set == 'heldout')")
    return {"psnr_db": float(held["psnr"].mean()), "ssim": float(held["ssim"].mean()),
            "depth_l1_cm": 100.0 * float(held["depth_l1"].mean())}


def benchmark_seconds(benchmarks: Path, stage: str, split: str, scene: str) -> float:
    """Wall seconds of a job from its benchmark file (the last run), nan when there is none."""
    for path in (benchmarks / stage / split / f"{scene}.tsv", benchmarks / stage / split / scene / "default.tsv"):
        if path.is_file():
            return float(pd.read_csv(path, sep="\t")["s"].iloc[-1])
    return math.nan


def scene_row(results: Path, benchmarks: Path, split: str, scene: str, bounds: Bounds) -> dict:
    folder = results / split / scene
    stats = _read_json(folder / "exploration_stats.json")
    coverage_path = folder / "exploration_coverage.json"
    coverage = _read_json(coverage_path) if coverage_path.exists() else {}
    row = {"scene": scene, "navigable_m2": coverage.get("navigable_m2", math.nan),
           "coverage": coverage.get("coverage_navigable", math.nan), "finished": stats["finished_reason"],
           "steps": stats["steps"], "frames": stats["frames_kept"], "collisions": stats["collisions"],
           **heldout_mean(folder / "default" / "map_quality.csv")}
    row.update({key: benchmark_seconds(benchmarks, stage, split, scene) for key, stage in SECONDS.items()})
    row["meets"] = bool(row["coverage"] >= bounds.min_coverage and row["psnr_db"] >= bounds.min_psnr)
    return row


def scene_quality_table(results: Path, benchmarks: Path, split: str, scenes: list[str], bounds: Bounds) -> pd.DataFrame:
    return pd.DataFrame([scene_row(results, benchmarks, split, s, bounds) for s in scenes], columns=list(COLUMNS))


def to_markdown(table: pd.DataFrame, split: str, bounds: Bounds) -> str:
    shown = table.copy()
    for key, digits in (("coverage", 4), ("psnr_db", 2), ("ssim", 3), ("depth_l1_cm", 2), ("navigable_m2", 1)):
        shown[key] = shown[key].map(lambda v, d=digits: "n/a" if pd.isna(v) else f"{v:.{d}f}")
    for key in SECONDS:
        shown[key] = shown[key].map(lambda v: "" if pd.isna(v) else f"{v:.0f}")
    lines = [f"# Exploration and map quality, split {split}", "",
             "| " + " | ".join(shown.columns) + " |", "|" + "---|" * len(shown.columns)]
    lines += ["| " + " | ".join(str(v) for v in row) + " |" for row in shown.itertuples(index=False)]
    lines += ["", f"{int(table['meets'].sum())} of {len(table)} scenes have coverage >= {bounds.min_coverage} and "
              f"held-out PSNR >= {bounds.min_psnr} dB; coverage min {table['coverage'].min():.4f}, "
              f"PSNR min {table['psnr_db'].min():.2f} dB."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m steps.evaluation.scene_quality", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--split", required=True)
    parser.add_argument("--scenes", nargs="+", required=True)
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--benchmarks", type=Path, default=Path("benchmarks"))
    parser.add_argument("--csv", type=Path, required=True)
    parser.add_argument("--markdown", type=Path)
    parser.add_argument("--min-coverage", type=float, default=Bounds.min_coverage)
    parser.add_argument("--min-psnr", type=float, default=Bounds.min_psnr)
    parser.add_argument("--log", type=Path)
    args = parser.parse_args(argv)
    log = setup_logging(args.log)
    bounds = Bounds(args.min_coverage, args.min_psnr)
    try:
        table = scene_quality_table(args.results, args.benchmarks, args.split, args.scenes, bounds)
    except (FileNotFoundError, ValueError, KeyError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    write_text(args.csv, table.to_csv(index=False, float_format="%.4f"))
    if args.markdown is not None:
        write_text(args.markdown, to_markdown(table, args.split, bounds))
    log.info("scene quality of %s: %d of %d scenes meet the bounds", args.split, int(table["meets"].sum()), len(table))
    return 0


if __name__ == "__main__":
    sys.exit(main())
