"""Matching seconds per episode of matching-only variants, measured in one run on one scene's
stored artifacts (the default's instances, renders and features), printed as ratios to the first.

    PATH=.venv/bin:$PATH OMP_WAIT_POLICY=passive python bench/bench_match_latency.py \\
        --scene KpIRLyOzbRQ --variants default escalate block_rescore_8 [--root results/val] [--work /tmp/bench_latency]

Each variant runs the stage's own command (``python -m steps.matching match --configfile
config/config.yaml --variant V``) one after the other; the stage times every episode without its
feature extraction (selections.csv ``seconds``, the summary's median and mean). Only variants that
change the ``matching`` section (not the renders or the map) are meaningful here. Run it on an idle
machine: the ratios are the number to read, the absolute seconds vary between machines and runs.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def match_command(scene_dir: Path, variant_dir: Path, out: Path, variant: str) -> list[str]:
    return [sys.executable, "-m", "steps.matching", "match",
            "--goal-images", str(scene_dir / "goal_images.h5"), "--instances", str(variant_dir / "instances.h5"),
            "--renders", str(variant_dir / "renders.h5"), "--render-features", str(variant_dir / "render_features.h5"),
            "--goal-features", str(variant_dir / "goal_features.h5"), "--gaussians", str(variant_dir / "gaussians.pt"),
            "--out-matches", str(out / "matches.csv"), "--out-selections", str(out / "selections.csv"),
            "--summary", str(out / "summary.json"),
            "--configfile", str(ROOT / "config" / "config.yaml"), "--variant", variant]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scene", required=True)
    parser.add_argument("--variants", nargs="+", default=["default", "escalate", "block_rescore_8"])
    parser.add_argument("--root", type=Path, default=ROOT / "results" / "val")
    parser.add_argument("--work", type=Path, default=Path("/tmp/bench_latency"))
    args = parser.parse_args()
    scene_dir = args.root / args.scene
    variant_dir = scene_dir / "default"
    for path in (scene_dir / "goal_images.h5", variant_dir / "render_features.h5"):
        if not path.is_file():
            print(f"error: {path} is missing (run the main job first)", file=sys.stderr)
            return 2
    results = {}
    for variant in args.variants:
        out = args.work / args.scene / variant
        out.mkdir(parents=True, exist_ok=True)
        start = time.perf_counter()
        done = subprocess.run(match_command(scene_dir, variant_dir, out, variant), cwd=ROOT, capture_output=True, text=True)
        if done.returncode != 0:
            print(f"error: variant {variant}: {done.stderr.strip().splitlines()[-1] if done.stderr else done.returncode}",
                  file=sys.stderr)
            return 2
        summary = json.loads((out / "summary.json").read_text())
        results[variant] = summary
        print(f"{variant}: {summary['episodes']} episodes, median {summary['seconds_median']:.2f} s, "
              f"mean {summary['seconds_mean']:.2f} s per episode, escalated {summary.get('escalated_episodes', 0)}, "
              f"re-scored pairs {summary['rescored_pairs']} (wall {time.perf_counter() - start:.0f} s)", flush=True)
    base = args.variants[0]
    for variant in args.variants[1:]:
        print(f"{variant} / {base}: median x{results[variant]['seconds_median'] / results[base]['seconds_median']:.2f}, "
              f"mean x{results[variant]['seconds_mean'] / results[base]['seconds_mean']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
