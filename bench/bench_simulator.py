"""Simulator throughput and the oracle's success / SPL on an episode dataset.

    python bench/bench_simulator.py --episodes-root results/world/episodes --split val
        --scene-dir results/world/scene_datasets [--steps 200] [--limit N] [config args]

Prints steps per second (step + render of RGB, depth and ids) at the configured resolution
(480x640 by default) and at half of it, pose-only steps per second, then the oracle's
success, SPL and soft SPL over the split's episodes (pose-only; the oracle needs no images).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from steps.agents import AgentContext, make_agent
from steps.cli import add_config_arguments, resolve_config
from steps.datasets.iin import read_split
from steps.sim.factory import open_simulator
from steps.sim.interface import Action, SensorParams, SimulatorParams
from steps.sim.metrics import summarise
from steps.sim.params import simulator_params
from steps.navigation.runner import run_episodes

# A fixed walk: mostly forward with turns, so that frames change and some steps collide.
PATTERN = [Action.MOVE_FORWARD] * 3 + [Action.TURN_LEFT] + [Action.MOVE_FORWARD] * 2 + [Action.TURN_RIGHT] * 2


def steps_per_second(params: SimulatorParams, episode, scene_dir: Path, steps: int, render: bool) -> float:
    sim = open_simulator(params, episode, scene_dir)
    try:
        sim.reset(episode, render=render)
        sim.step(Action.TURN_LEFT, render=render)  # warm-up: GL context, framebuffers
        start = time.perf_counter()
        for k in range(steps):
            sim.step(PATTERN[k % len(PATTERN)], render=render)
        return steps / (time.perf_counter() - start)
    finally:
        sim.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes-root", type=Path, required=True)
    parser.add_argument("--split", default="val")
    parser.add_argument("--scene-dir", type=Path, required=True, help="scene folder, folder of scene folders, or scene-datasets root")
    parser.add_argument("--steps", type=int, default=200, help="timed steps per resolution")
    parser.add_argument("--limit", type=int, help="at most this many oracle episodes per scene")
    add_config_arguments(parser)
    args = parser.parse_args(argv)
    config = resolve_config(args)
    params = simulator_params(config)
    scenes = read_split(args.episodes_root, args.split)
    episodes = [e for content in scenes.values() for e in content.episodes[: args.limit]]
    if not episodes:
        print(f"no episodes in {args.episodes_root}/{args.split}", file=sys.stderr)
        return 2
    s = params.sensor
    half = replace(params, sensor=SensorParams(s.width // 2, s.height // 2, s.hfov, s.min_depth, s.max_depth))
    print(f"backend {params.backend}, scene {episodes[0].scene_name}, {args.steps} steps each")
    for label, p, render in ((f"{s.width}x{s.height}", params, True), (f"{s.width // 2}x{s.height // 2}", half, True),
                             ("pose only", params, False)):
        rate = steps_per_second(p, episodes[0], args.scene_dir, args.steps, render)
        print(f"  {label:>10}: {rate:8.1f} steps/s ({1000 / rate:6.1f} ms/step)")
    start = time.perf_counter()
    metrics, _ = run_episodes(episodes, lambda e: open_simulator(params, e, args.scene_dir),
                              lambda sim: make_agent("oracle", {}, AgentContext(sim)), progress=False)
    seconds = time.perf_counter() - start
    means = summarise(metrics.to_dict("records"))
    print(f"oracle on {args.split} ({len(scenes)} scenes, {len(metrics)} episodes, {seconds:.1f} s): "
          f"success {means['success']:.3f}, spl {means['spl']:.3f}, soft_spl {means['soft_spl']:.3f}, "
          f"{means['num_steps']:.1f} steps, {means['collisions']:.2f} collisions per episode")
    failed = metrics[metrics["success"] < 1]
    if len(failed):
        print("failed episodes:\n" + failed[["scene", "episode_id", "start_distance_to_goal", "distance_to_goal", "num_steps"]].to_string(index=False))
    print(f"mean geodesic start distance {np.mean(metrics['start_distance_to_goal']):.2f} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
