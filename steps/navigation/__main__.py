"""The navigation stage: run an agent over a split's episodes and write the metrics and trajectory tables.

    python -m steps.navigation --episodes-root results/world/episodes --split val
                        --scene-dir results/world/scene_datasets
                        --out-metrics M.csv --out-trajectories T.csv
                        [--scene SceneID ...] [--agent oracle|gaussnav] [--limit N] [--log LOG] [config args]
                        [--navmap NPZ_OR_TEMPLATE --goals CSV [--out-agent CSV]] [--no-progress]
                        [--goal-candidates CSV --goal-images H5]   (gaussnav with navigation.verify)

The ``gaussnav`` agent needs ``--navmap`` (the scene's ``navmap.npz``; with several scenes a
template holding ``{scene}``, e.g. ``results/val/{scene}/default/navmap.npz``) and ``--goals`` (the
grounding stage's goals table, one row per episode; ``{scene}`` allowed too). ``--out-agent``
writes its per-episode record (goal source, stop reason, stop region, replans; docs/navigation.md).

``--scene-dir`` is a scene's folder, a folder of scene folders or the scene-datasets root (built-in
backend), or the habitat ``scenes_dir`` (habitat_sim backend; default ``simulator.habitat.scenes_dir``).
Config args: ``--config-json`` or ``--configfile FILE.. [--variant V]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import pandas as pd

from .. import config as cfg
from ..agents import AGENTS, ARTIFACTS, VERIFY_ARTIFACTS, AgentContext, make_agent
from ..agents.gaussnav import RECORD_COLUMNS, read_goals_table
from ..cli import add_config_arguments, resolve_config, setup_logging
from ..datasets.iin import DatasetFormatError, read_split
from ..navmap.store import NavMapFileError
from ..params import ParamsError
from ..sim.factory import open_simulator
from ..sim.metrics import summarise
from ..sim.params import simulator_params
from .runner import run_episodes, write_table


def check_goals_cover(episodes, artifacts: dict[str, dict[str, Path]]) -> None:
    """Every episode needs a row in its scene's goals table (a row may say "no goal")."""
    tables: dict[Path, set] = {}
    for e in episodes:
        path = artifacts[e.scene_name]["goals"]
        if path not in tables:
            tables[path] = set(read_goals_table(path))
        if (e.scene_name, str(e.episode_id)) not in tables[path]:
            raise ValueError(f"{path}: no row for scene {e.scene_name} episode {e.episode_id}")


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
    parser.add_argument("--navmap", help="gaussnav: the scene's navmap.npz, or a template with {scene}")
    parser.add_argument("--goals", help="gaussnav: the goals table (CSV), or a template with {scene}")
    parser.add_argument("--goal-candidates", help="gaussnav with navigation.verify: goal_candidates.csv, or a template with {scene}")
    parser.add_argument("--goal-images", help="gaussnav with navigation.verify: the scene's goal_images.h5, or a template with {scene}")
    parser.add_argument("--out-agent", type=Path, help="gaussnav: per-episode agent record CSV")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar (workflow logs)")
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
        # A name is a content file's: a SceneID, or one floor of a dataset scene (<SceneID>_f<k>,
        # steps/datasets/floors.py) whose episodes still name their SceneID.
        unit_of = {id(e): n for n in names for e in scenes[n].episodes[: args.limit]}
        shared = sorted({e.scene_name for e in episodes if sum(1 for n in names if n.split("_f")[0] == e.scene_name) > 1})
        if shared and args.agent != "oracle":
            raise ValueError(f"scene(s) {shared}: several floors in one call; run one floor per call (--scene <SceneID>_f<k>)")
        templates = {"navmap": args.navmap, "goals": args.goals, "goal_candidates": args.goal_candidates,
                     "goal_images": args.goal_images}
        needed = ARTIFACTS[args.agent]
        if args.agent == "gaussnav" and config.get("navigation", {}).get("verify", {}).get("enabled"):
            needed = needed + VERIFY_ARTIFACTS
        absent = [f"--{k.replace('_', '-')}" for k in needed if not templates[k]]
        if absent:
            raise ValueError(f"agent {args.agent} needs {', '.join(absent)}")
        artifacts = {n: {k: Path(templates[k].replace("{scene}", n)) for k in needed} for n in names}
        for n, paths in artifacts.items():
            for key, path in paths.items():
                if not path.is_file():
                    raise FileNotFoundError(f"{path}: {key} of scene {n} does not exist")
        if "goals" in needed:
            check_goals_cover(episodes, artifacts)
        current: dict[str, str] = {}
        agents: list = []

        def open_scene(episode):
            current["scene"] = unit_of[id(episode)]
            return open_simulator(params, episode, args.scene_dir)

        def scene_agent(sim):
            agents.append(make_agent(args.agent, config, AgentContext(sim, artifacts[current["scene"]])))
            return agents[-1]

        start = time.perf_counter()
        metrics, trajectories = run_episodes(episodes, open_scene, scene_agent, progress=not args.no_progress)
        write_table(metrics, args.out_metrics)
        write_table(trajectories, args.out_trajectories)
        if args.out_agent is not None:
            records = [r for a in agents for r in getattr(a, "records", [])]
            write_table(pd.DataFrame(records, columns=list(RECORD_COLUMNS)), args.out_agent)
    except (cfg.ConfigError, ParamsError, NavMapFileError, ValueError, FileNotFoundError, ImportError,
            DatasetFormatError) as error:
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
