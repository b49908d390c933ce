"""Evaluation: the paper's tables, regenerated from a split's per-variant artifacts (CSV + Markdown).

    python -m steps.evaluation.tables --manifest-json JSON --out-dir results/val/tables [--seed 0] [--log FILE]

The manifest (built by the workflow from the stage graph, ``rules/common.smk``) names, per table
role, the variants and their artifacts::

    {"labels": {variant: label}, "navigation": {variant: {"episodes": [...], "goals": [...]}},
     "localization": {variant: {"goals": [...]}}, "instances": {variant: [instances_eval.csv ...]},
     "map_quality": [map_quality.csv ...], "benchmarks": "benchmarks", "split": "val",
     "roles": {"main": [...], "ablations": [...], "error_analysis": [...], "nvs": [...],
               "classifier": {"with": v, "without": v}}, "reference": v}

Tables (each ``<name>.csv`` and ``<name>.md``; columns named as in the paper):

- ``main_results``, ``ablations``, ``error_analysis``: Success, SPL (and soft SPL, success within 1 m
  of the object, match success) with 95% bootstrap intervals, and for every row but the reference the
  paired difference in Success against it (bootstrap interval, McNemar's exact p).
- ``classifier``: match success and matching seconds per goal category, with and without the classifier.
- ``nvs``: match success and matching seconds per NVS setting (n_v, direction, GT renders).
- ``instance_counts``: found / true instances seen per category and segmentation source.
- ``rendering_quality``: held-out PSNR, SSIM, depth L1 per scene.
- ``efficiency``: wall seconds per stage per scene (from Snakemake's benchmark files) and navigation
  frames per second (actions / navigate-stage seconds).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..atomic import atomic_path, write_text
from ..cli import setup_logging
from .metrics import paired_difference, read_episode_tables, summarise_metrics

CATEGORIES = ("chair", "sofa", "plant", "bed", "toilet", "tv_monitor")
RESAMPLES = 2000


def _fmt(value, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return f"{value:.{digits}f}"
    return str(value)


def markdown(frame: pd.DataFrame, digits: int = 3) -> str:
    """A GitHub Markdown table of ``frame`` (floats to ``digits`` places, NaN as '-')."""
    header = "| " + " | ".join(map(str, frame.columns)) + " |"
    rule = "|" + "|".join("---" for _ in frame.columns) + "|"
    rows = ["| " + " | ".join(_fmt(v, digits) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join([header, rule, *rows]) + "\n"


def write_table(out_dir: Path, name: str, frame: pd.DataFrame, title: str, digits: int = 3) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    with atomic_path(out_dir / f"{name}.csv") as tmp:
        frame.to_csv(tmp, index=False, float_format="%.6g")
    write_text(out_dir / f"{name}.md", f"## {title}\n\n" + markdown(frame, digits))


def _interval(row: Mapping, name: str) -> str:
    low, high = row.get(f"{name}_ci_low", math.nan), row.get(f"{name}_ci_high", math.nan)
    return "-" if not (math.isfinite(low) and math.isfinite(high)) else f"[{low:.3f}, {high:.3f}]"


def navigation_table(episodes: Mapping[str, pd.DataFrame], variants: Sequence[str], labels: Mapping[str, str],
                     reference: str | None, seed: int, first_column: str) -> pd.DataFrame:
    """One row per variant: the navigation metrics with intervals, and Success paired against ``reference``."""
    rows = []
    for variant in variants:
        if variant not in episodes:
            continue
        m = summarise_metrics(episodes[variant], variant, seed, RESAMPLES)
        row = {first_column: labels.get(variant, variant), "variant": variant, "Episodes": m["episodes"],
               "Success": m["success"], "Success 95% CI": _interval(m, "success"), "SPL": m["spl"],
               "SPL 95% CI": _interval(m, "spl"), "Soft SPL": m["soft_spl"],
               "Success (1 m of object)": m["success_object_1m"], "Match success": m.get("match_success", math.nan)}
        if reference is not None and reference in episodes and variant != reference:
            d = paired_difference(episodes[variant], episodes[reference], "success", seed, RESAMPLES)
            row["Success diff. vs reference"] = d["difference"]
            row["diff. 95% CI"] = "-" if not math.isfinite(d["ci_low"]) else f"[{d['ci_low']:.3f}, {d['ci_high']:.3f}]"
            row["McNemar p"] = d["mcnemar_p"]
        else:
            row["Success diff. vs reference"], row["diff. 95% CI"], row["McNemar p"] = math.nan, "-", math.nan
        rows.append(row)
    return pd.DataFrame(rows)


def read_goal_tables(paths: Sequence[str | Path]) -> pd.DataFrame:
    frames = []
    for path in paths:
        if not Path(path).is_file():
            raise FileNotFoundError(f"{path}: goals table does not exist")
        frames.append(pd.read_csv(path, dtype={"scene": str, "episode_id": str, "true_category": str}))
    return pd.concat(frames, ignore_index=True)


def per_category(goals: pd.DataFrame) -> dict[str, tuple[float, float, int]]:
    """category -> (match success, mean matching seconds, episodes), by the goal's true category."""
    out = {}
    for category in CATEGORIES:
        g = goals[goals["true_category"] == category]
        out[category] = (float(g["correct"].mean()) if len(g) else math.nan,
                         float(pd.to_numeric(g["match_seconds"], errors="coerce").mean()) if len(g) else math.nan, len(g))
    return out


def classifier_table(with_goals: pd.DataFrame, without_goals: pd.DataFrame) -> pd.DataFrame:
    """The paper's classifier table: per category, match success and seconds without / with the classifier."""
    rows = []
    for method, goals in (("w.o. clf", without_goals), ("w. clf", with_goals)):
        stats = per_category(goals)
        rows.append({"Method": method, "Metric": "Success", **{c: stats[c][0] for c in CATEGORIES},
                     "All": float(goals["correct"].mean()) if len(goals) else math.nan})
        rows.append({"Method": method, "Metric": "Time (s)", **{c: stats[c][1] for c in CATEGORIES},
                     "All": float(pd.to_numeric(goals["match_seconds"], errors="coerce").mean()) if len(goals) else math.nan})
    return pd.DataFrame(rows)


def localization_table(goals: Mapping[str, pd.DataFrame], variants: Sequence[str], labels: Mapping[str, str]) -> pd.DataFrame:
    """Match success, matching seconds and goal error per variant (the NVS table's shape)."""
    rows = []
    for variant in variants:
        if variant not in goals:
            continue
        g = goals[variant]
        error = pd.to_numeric(g["goal_error_m"], errors="coerce")
        rows.append({"Setting": labels.get(variant, variant), "variant": variant, "Episodes": len(g),
                     "Success": float(g["correct"].mean()) if len(g) else math.nan,
                     "Time (s)": float(pd.to_numeric(g["match_seconds"], errors="coerce").mean()) if len(g) else math.nan,
                     "Median goal error (m)": float(error.median()) if error.notna().any() else math.nan,
                     "No goal": int((g["goal_source"] == "none").sum())})
    return pd.DataFrame(rows)


def instance_count_table(evaluations: Mapping[str, Sequence[str | Path]], labels: Mapping[str, str]) -> pd.DataFrame:
    """Found / true-seen instances per category, summed over scenes, per variant (segmentation)."""
    rows = []
    for variant, paths in evaluations.items():
        frame = pd.concat([pd.read_csv(p, dtype={"scene": str}) for p in paths], ignore_index=True)
        for category in (*CATEGORIES, "overall"):
            c = frame[frame["category"] == category]
            seen = int(c["true_seen"].sum())
            rows.append({"Map": labels.get(variant, variant), "Segmentation": ",".join(sorted(set(c["segmentation"].astype(str)))),
                         "Category": category, "True in scenes": int(c["true_in_scene"].sum()), "True seen": seen,
                         "Instances": int(c["instances"].sum()), "Correct": int(c["correct"].sum()),
                         "Found": int(c["found"].sum()), "Merges": int(c["merges"].sum()), "Splits": int(c["splits"].sum()),
                         "Recall": int(c["found"].sum()) / seen if seen else math.nan})
    return pd.DataFrame(rows)


def rendering_quality_table(paths: Sequence[str | Path]) -> pd.DataFrame:
    rows = []
    for path in paths:
        frame = pd.read_csv(path)
        held = frame[frame["set"] == "heldout"]
        scene = Path(path).parent.parent.name
        rows.append({"Scene": scene, "Held-out frames": len(held), "PSNR (dB)": held["psnr"].mean(),
                     "PSNR full (dB)": held["psnr_full"].mean(), "SSIM": held["ssim"].mean(),
                     "Depth L1 (cm)": 100 * held["depth_l1"].mean(), "Semantic acc.": held["semantic_accuracy"].mean()})
    return pd.DataFrame(rows)


def efficiency_table(benchmarks: Path, split: str, navigation: Mapping[str, Mapping]) -> pd.DataFrame:
    """Wall seconds per stage and scene (default variant) from ``benchmarks/<stage>/<split>/...``, and
    navigation frames per second (actions over the navigate stage's seconds)."""
    rows: dict[str, dict] = {}
    if benchmarks.is_dir():
        for tsv in sorted(benchmarks.glob(f"*/{split}/**/*.tsv")):
            parts = tsv.relative_to(benchmarks).parts  # stage, split, scene[, variant].tsv
            stage = parts[0]
            scene = parts[2] if len(parts) > 3 else parts[2].removesuffix(".tsv")
            variant = parts[3].removesuffix(".tsv") if len(parts) > 3 else "default"
            if variant != "default":
                continue
            seconds = float(pd.read_csv(tsv, sep="\t")["s"].iloc[-1])
            rows.setdefault(scene, {"Scene": scene})[f"{stage} (s)"] = seconds
    table = pd.DataFrame(list(rows.values()))
    default = navigation.get("default")
    if default is not None and len(table):
        episodes = read_episode_tables(default["episodes"])
        steps = episodes.groupby("scene")["num_steps"].sum()
        if "navigate (s)" in table.columns:
            table["navigation FPS"] = [steps.get(s, math.nan) / t if t else math.nan
                                       for s, t in zip(table["Scene"], table["navigate (s)"])]
    return table


TABLE_NAMES = ("main_results", "ablations", "error_analysis", "classifier", "nvs", "instance_counts",
               "rendering_quality", "efficiency")


def build_tables(manifest: Mapping, out_dir: Path, seed: int) -> list[str]:
    """Every table of :data:`TABLE_NAMES` (a table whose role the manifest leaves empty has no rows)."""
    labels = manifest.get("labels", {})
    roles = manifest.get("roles", {})
    reference = manifest.get("reference")
    navigation = manifest.get("navigation", {})
    episodes = {v: read_episode_tables(a["episodes"], a.get("goals", [])) for v, a in navigation.items()}
    goals = {v: read_goal_tables(a["goals"]) for v, a in {**manifest.get("localization", {}), **navigation}.items()
             if a.get("goals")}
    tables: dict[str, tuple[pd.DataFrame, str, int]] = {}
    for name, role, title, column in (("main_results", "main", "Main results (GaussNav and its oracle upper bounds)", "Method"),
                                      ("ablations", "ablations", "Ablations", "Ablations"),
                                      ("error_analysis", "error_analysis", "Error analysis", "Setting")):
        tables[name] = (navigation_table(episodes, roles.get(role) or [], labels, reference, seed, column), title, 3)
    clf = roles.get("classifier") or {}
    if clf.get("with") in goals and clf.get("without") in goals:
        frame = classifier_table(goals[clf["with"]], goals[clf["without"]])
    else:
        frame = pd.DataFrame(columns=["Method", "Metric", *CATEGORIES, "All"])
    tables["classifier"] = (frame, "Match success and matching time per category, with and without the classifier", 3)
    tables["nvs"] = (localization_table(goals, roles.get("nvs") or [], labels),
                     "Novel view synthesis: match success and matching time", 3)
    tables["instance_counts"] = (instance_count_table(manifest.get("instances") or {}, labels),
                                 "Instances found vs true instances seen during exploration", 3)
    tables["rendering_quality"] = (rendering_quality_table(manifest.get("map_quality") or []),
                                   "Rendering quality of the Semantic Gaussians (held-out frames)", 2)
    tables["efficiency"] = (efficiency_table(Path(manifest.get("benchmarks", "benchmarks")), manifest.get("split", "val"),
                                             navigation), "Efficiency: wall seconds per stage and scene (2 CPU cores)", 1)
    for name in TABLE_NAMES:
        frame, title, digits = tables[name]
        write_table(out_dir, name, frame, title, digits)
    return list(TABLE_NAMES)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m steps.evaluation.tables", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--manifest-json", required=True, help="what the tables read (see above)")
    parser.add_argument("--out-dir", type=Path, required=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--log", type=Path)
    args = parser.parse_args(argv)
    log = setup_logging(args.log)
    try:
        manifest = json.loads(args.manifest_json)
        written = build_tables(manifest, args.out_dir, args.seed)
    except (ValueError, KeyError, FileNotFoundError, json.JSONDecodeError) as error:
        log.error("%s", error)
        print(f"error: {error}", file=sys.stderr)
        return 2
    log.info("tables written to %s: %s", args.out_dir, ", ".join(written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
