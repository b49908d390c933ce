"""The exploration stage: frontier exploration of one scene -> observations HDF5 (+ map PNG, stats JSON).

    python -m steps.explore --episodes .../content/<SceneID>.json.gz --split val --scene <SceneID> --scene-dir DIR \\
        --out results/val/<SceneID>/observations.h5 --map-png ... --stats ... [config args]

The exploration episode starts at the scene's first IIN episode's start pose (the paper explores
in the first episode of each scene). The agent sees its own RGB-D frames and poses only; the store
also keeps the semantic sensor's frames and its id -> category table (``Simulator.semantic_objects``)
for the segmentation sources and for evaluation. Ground-truth coverage is measured by the
evaluation step ``python -m steps.evaluation.coverage``.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .. import config as cfg
from ..atomic import write_json
from ..cli import add_config_arguments, resolve_config, setup_logging
from ..datasets.iin import DatasetFormatError, read_scene_episodes
from ..sim.factory import open_simulator
from ..sim.params import simulator_params
from .figures import exploration_map
from .run import explore, explorer_params, open_writer


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m steps.explore", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=Path, required=True, help="the scene's IIN content file <SceneID>.json.gz")
    parser.add_argument("--split", required=True)
    parser.add_argument("--scene", required=True)
    parser.add_argument("--scene-dir", type=Path, required=True, help="the scene's folder (built-in backend) or scenes root")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--map-png", type=Path, required=True)
    parser.add_argument("--stats", type=Path, required=True)
    add_config_arguments(parser)
    args = parser.parse_args(argv)
    log = setup_logging(args.log)
    try:
        config = resolve_config(args)
        content = read_scene_episodes(args.episodes)
        if not content.episodes:
            raise ValueError(f"scene {args.scene} has no episodes to start the exploration from")
        sim_params = simulator_params(config)
        params, keep = explorer_params(config)
        sim = open_simulator(sim_params, content.episodes[0], args.scene_dir)
        attributes = {"scene": args.scene, "split": args.split, "floor_height": float(content.episodes[0].start_position[1]),
                      "config": {k: config[k] for k in ("agent", "simulator", "explore") if k in config}}
        writer = open_writer(args.out, sim_params, attributes, config["explore"]["compression_level"])
        try:
            writer.set_semantic_objects(sim.semantic_objects())
            result = explore(sim, content.episodes[0], params, keep, writer)
            writer.close()
        except BaseException:
            writer.abort()
            raise
        stats = result.stats()
        stats["file_bytes"] = os.path.getsize(args.out)
        sim.close()
        write_json(args.stats, stats)
        exploration_map(args.map_png, result.explorer.maps, result.trajectory,
                        f"{args.scene}: {stats['steps']} steps, {stats['frames_kept']} frames, "
                        f"{stats['agent_explored_m2']:.0f} m^2 explored")
        log.info("explored %s: %s", args.scene, stats)
    except (cfg.ConfigError, DatasetFormatError, ValueError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
