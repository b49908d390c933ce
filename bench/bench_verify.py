"""Calibrate navigation.verify.min_inliers on the train split (never on val): how well do the RANSAC
inliers of a live frame against the goal image tell the goal object from its same-category
distractors (identical copies included)?

    python bench/bench_verify.py [--split train] [--episodes 40] [--distractors 2] [--csv FILE] [config args]

For each sampled episode of the split: the episode's goal image; the agent's own camera (the
simulator's RGB sensor at agent height) at a view point of the goal object, facing its centre (an
arrival at the right instance), and at a view point of up to ``--distractors`` other objects of
the same category, drawn at random (an arrival at a wrong one; exact copies among them). Each frame
is scored by :class:`steps.agents.verify.GoalVerifier` exactly as the agent scores it. Prints the
inlier distributions, the accept rate of true and wrong arrivals per threshold and the threshold
with the best balanced accuracy. A benchmark, not a test.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from steps.agents.verify import GoalVerifier, VerifyParams
from steps.cli import add_config_arguments, resolve_config
from steps.datasets.iin import read_split
from steps.geometry import quat_from_yaw
from steps.goals import render_goal_images, write_goal_images
from steps.matching.params import matching_params
from steps.sim.factory import open_simulator
from steps.sim.interface import AgentState
from steps.sim.params import simulator_params

THRESHOLDS = (5, 10, 15, 20, 25, 30, 40, 50, 60, 80, 100)


def facing(position: np.ndarray, target: np.ndarray) -> np.ndarray:
    d = np.asarray(target, float) - np.asarray(position, float)
    return np.asarray(quat_from_yaw(math.atan2(-d[0], -d[2])), float)


def frame_at(sim, episode, goal, rng) -> np.ndarray:
    """The agent's RGB at a random one of ``goal``'s best view points (top half by IoU), facing it."""
    points = goal.view_points[: max(1, len(goal.view_points) // 2)]
    point = np.array(points[int(rng.integers(len(points)))].position, float)
    sim.set_agent_state(AgentState(point, facing(point, goal.position)))
    return sim.observe(render=True).rgb


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--split", default="train")
    parser.add_argument("--episodes", type=int, default=40, help="episodes sampled over the split's scenes")
    parser.add_argument("--distractors", type=int, default=2, help="wrong same-category objects per episode")
    parser.add_argument("--episodes-root", type=Path, default=Path("results/world/episodes"))
    parser.add_argument("--scene-dir", type=Path, default=Path("results/world/scene_datasets"))
    parser.add_argument("--csv", type=Path, help="one row per scored frame")
    parser.add_argument("--seed", type=int, default=0)
    add_config_arguments(parser)
    args = parser.parse_args(argv)
    config = resolve_config(args)
    matching = matching_params(config)
    params = VerifyParams(True, 0, 2, config["navigation"]["verify"]["max_side"])
    rng = np.random.default_rng(args.seed)
    scenes = read_split(args.episodes_root, args.split)
    per_scene = max(1, math.ceil(args.episodes / len(scenes)))
    rows = []
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="bench_verify_") as tmp:
        for name, content in sorted(scenes.items()):
            chosen = [content.episodes[i] for i in sorted(rng.choice(len(content.episodes),
                                                                     min(per_scene, len(content.episodes)), replace=False))]
            sim = open_simulator(simulator_params(config), chosen[0], args.scene_dir)
            try:
                goal_path = Path(tmp) / f"{name}.h5"
                write_goal_images(goal_path, render_goal_images(sim, name, chosen, progress=False))
                verifier = GoalVerifier(params, matching, goal_path, config["seed"])
                copies = {}
                for episode in chosen:
                    sim.reset(episode, render=False)
                    goal = episode.goal
                    same = [g for g in content.goals.values()
                            if g.object_category == goal.object_category and g.object_id != goal.object_id and g.view_points]
                    rng.shuffle(same)
                    trials = [("true", goal)] + [("wrong", g) for g in same[: args.distractors]]
                    for kind, target in trials:
                        inliers = verifier.score(episode.episode_id, frame_at(sim, episode, target, rng))
                        rows.append({"scene": name, "episode_id": episode.episode_id, "category": goal.object_category,
                                     "kind": kind, "object_id": target.object_id, "inliers": inliers})
                        print(rows[-1], flush=True)
                    copies[episode.episode_id] = len(same)
            finally:
                sim.close()
    true = np.array([r["inliers"] for r in rows if r["kind"] == "true"])
    wrong = np.array([r["inliers"] for r in rows if r["kind"] == "wrong"])
    print(f"\n{len(true)} true and {len(wrong)} wrong arrivals, {time.perf_counter() - start:.0f} s")
    for label, values in (("true", true), ("wrong", wrong)):
        print(f"{label:5s} inliers: p10 {np.percentile(values, 10):.0f}, median {np.median(values):.0f}, "
              f"p90 {np.percentile(values, 90):.0f}")
    print("\n| min_inliers | true accepted | wrong accepted | balanced accuracy |\n|---|---|---|---|")
    best = max(THRESHOLDS, key=lambda t: (np.mean(true >= t) + np.mean(wrong < t)) / 2)
    for t in THRESHOLDS:
        print(f"| {t} | {np.mean(true >= t):.2f} | {np.mean(wrong >= t):.2f} | {(np.mean(true >= t) + np.mean(wrong < t)) / 2:.3f} |")
    print(f"\nbest balanced accuracy at min_inliers = {best}")
    if args.csv is not None:
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        with open(args.csv, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
