"""The navigation stage: run an agent over a split's episodes and write the metrics and trajectory tables.

    python -m steps.navigation --episodes-root results/world/episodes --split val
                        --scene-dir results/world/scene_datasets
                        --out-metrics M.csv --out-trajectories T.csv
                        [--scene SceneID ...] [--agent oracle] [--limit N] [--log LOG] [config args]

``--scene-dir`` is a scene's folder, a folder of scene folders or the scene-datasets root (built-in
backend), or the habitat ``scenes_dir`` (habitat_sim backend; default ``simulator.habitat.scenes_dir``).
Config args: ``--config-json`` or ``--configfile FILE.. [--variant V]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .. import config as cfg
from ..agents import AGENTS, AgentContext, make_agent
from ..cli import add_config_arguments, resolve_config, setup_logging
from ..datasets.iin import DatasetFormatError, read_split
from ..sim.factory import open_simulator
from ..sim.metrics import summarise
from ..sim.params import simulator_params
from .runner import run_episodes, write_table


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m steps.navigation", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes-root", type=Path, required=True, help="holds {split}/{split}.json.gz and {split}/content/")
    parser.add_argument("--split", required=True)
    parser.add_argument("--scene", nargs="*", help="only these SceneIDs (default: every scene of the split)")
    parser.add_argument("--scene-dir", type=Path, help="where the scenes are (see above)")
    parser.add_argument("--out-metrics", type=Path, required=True, help="per-episode metrics CSV")
    parser.add_argument("--out-trajectories", type=Path, required=True, help="per-step poses CSV (long format)")
    parser.add_argument("--agent", default="oracle", choices=AGENTS)
    parser.add_argument("--limit", type=int, help="at most this many episodes per scene")
    add_config_arguments(parser)
    args = parser.parse_args(argv)
    log = setup_logging(args.log)
    try:
        config = resolve_config(args)
        params = simulator_params(config)
        scenes = read_split(args.episodes_root, args.split)
        names = args.scene or sorted(scenes)
        missing = [n for n in names if n not in scenes]
        if missing:
            raise ValueError(f"scene(s) {missing} have no episodes in {args.episodes_root}/{args.split}")
        episodes = [e for n in names for e in scenes[n].episodes[: args.limit]]
        start = time.perf_counter()
        metrics, trajectories = run_episodes(
            episodes, lambda e: open_simulator(params, e, args.scene_dir), lambda sim: make_agent(args.agent, config, AgentContext(sim)))
        write_table(metrics, args.out_metrics)
        write_table(trajectories, args.out_trajectories)
    except (cfg.ConfigError, ValueError, FileNotFoundError, ImportError, DatasetFormatError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    means = summarise(metrics.to_dict("records"))
    log.info("%s on %s/%s (%s backend): %d episodes, success %.3f, spl %.3f, soft_spl %.3f, "
             "distance_to_goal %.3f m, %.1f steps, %.1f collisions, %.1f s", args.agent, args.split, ",".join(names),
             params.backend, len(metrics), means["success"], means["spl"], means["soft_spl"], means["distance_to_goal"],
             means["num_steps"], means["collisions"], time.perf_counter() - start)
    return 0


if __name__ == "__main__":
    sys.exit(main())
