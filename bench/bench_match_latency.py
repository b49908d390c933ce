"""Matching seconds per episode of matching-only variants, measured in one run on one scene's
stored artifacts (the default's instances, renders and features), printed as ratios to the first.

    PATH=.venv/bin:$PATH OMP_WAIT_POLICY=passive python bench/bench_match_latency.py \\
        --scene KpIRLyOzbRQ --variants default escalate block_rescore_8 [--root results/val] [--work /tmp/bench_latency]
    # one variant, two versions of the code (e.g. a worktree of an older commit, then this one):
    python bench/bench_match_latency.py --scene KpIRLyOzbRQ --variants default --checkouts /tmp/old .

Each variant runs the stage's own command (``python -m steps.matching match --configfile
config/config.yaml --variant V``) one after the other, in each checkout (its code and config);
the stage times every episode without its feature extraction (selections.csv ``seconds``, the
summary's median and mean). Only variants that change the ``matching`` section (not the renders
or the map) are meaningful here. Run it on an idle machine: the ratios are the number to read,
the absolute seconds vary between machines and runs (by up to a third on this one).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def match_command(scene_dir: Path, variant_dir: Path, out: Path, variant: str, checkout: Path = ROOT) -> list[str]:
    return [sys.executable, "-m", "steps.matching", "match",
            "--goal-images", str(scene_dir / "goal_images.h5"), "--instances", str(variant_dir / "instances.h5"),
            "--renders", str(variant_dir / "renders.h5"), "--render-features", str(variant_dir / "render_features.h5"),
            "--goal-features", str(variant_dir / "goal_features.h5"), "--gaussians", str(variant_dir / "gaussians.pt"),
            "--out-matches", str(out / "matches.csv"), "--out-selections", str(out / "selections.csv"),
            "--summary", str(out / "summary.json"),
            "--configfile", str(checkout / "config" / "config.yaml"), "--variant", variant]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scene", required=True)
    parser.add_argument("--variants", nargs="+", default=["default", "escalate", "block_rescore_8"])
    parser.add_argument("--root", type=Path, default=ROOT / "results" / "val")
    parser.add_argument("--work", type=Path, default=Path("/tmp/bench_latency"))
    parser.add_argument("--checkouts", nargs="+", type=Path, default=[ROOT],
                        help="repository checkouts whose code runs each variant (default: this one)")
    args = parser.parse_args()
    scene_dir = args.root / args.scene
    variant_dir = scene_dir / "default"
    for path in (scene_dir / "goal_images.h5", variant_dir / "render_features.h5"):
        if not path.is_file():
            print(f"error: {path} is missing (run the main job first)", file=sys.stderr)
            return 2
    results = {}
    runs = [(variant, checkout.resolve()) for variant in args.variants for checkout in args.checkouts]
    for variant, checkout in runs:
        name = variant if len(args.checkouts) == 1 else f"{variant} @ {checkout}"
        out = args.work / args.scene / variant / str(len(results))
        out.mkdir(parents=True, exist_ok=True)
        start = time.perf_counter()
        done = subprocess.run(match_command(scene_dir, variant_dir, out, variant, checkout), cwd=checkout,
                              capture_output=True, text=True)
        if done.returncode != 0:
            print(f"error: {name}: {done.stderr.strip().splitlines()[-1] if done.stderr else done.returncode}",
                  file=sys.stderr)
            return 2
        summary = json.loads((out / "summary.json").read_text())
        results[name] = summary
        print(f"{name}: {summary['episodes']} episodes, median {summary['seconds_median']:.2f} s, "
              f"mean {summary['seconds_mean']:.2f} s per episode, escalated {summary.get('escalated_episodes', 0)}, "
              f"re-scored pairs {summary['rescored_pairs']} (wall {time.perf_counter() - start:.0f} s)", flush=True)
    names = list(results)
    for name in names[1:]:
        print(f"{name} / {names[0]}: median x{results[name]['seconds_median'] / results[names[0]]['seconds_median']:.2f}, "
              f"mean x{results[name]['seconds_mean'] / results[names[0]]['seconds_mean']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
