"""The exploration stage: frontier exploration of one scene -> observations HDF5 (+ map PNG, stats JSON).

    python -m steps.explore --episodes .../content/<SceneID>.json.gz --split val --scene <SceneID> --scene-dir DIR \\
        --out results/val/<SceneID>/observations.h5 --map-png ... --stats ... [config args]

The exploration episode starts at the scene's first IIN episode's start pose (the paper explores
in the first episode of each scene).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from .. import config as cfg
from ..cli import add_config_arguments, resolve_config, setup_logging
from ..datasets.iin import DatasetFormatError, read_scene_episodes
from ..sim.factory import open_simulator
from ..sim.params import simulator_params
from ..world.files import load_mesh_objects
from ..world.navgrid import NavGrid
from .coverage import coverage
from .figures import exploration_map
from .run import explore, explorer_params, open_writer
from .store import ObservationReader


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
                      "config": {k: config[k] for k in cfg.stage_sections("explore") if k in config}}
        writer = open_writer(args.out, sim_params, attributes, config["explore"]["compression_level"])
        try:
            result = explore(sim, content.episodes[0], params, keep, writer)
        except BaseException:
            writer.abort()
            raise
        writer.close()
        stats = result.stats()
        stats["file_bytes"] = os.path.getsize(args.out)
        with ObservationReader(args.out) as reader:
            poses = reader.c2w
        if sim_params.backend == "builtin":
            grid = NavGrid.load(sim.scene.navgrid)
            primitives = [p for o in load_mesh_objects(sim.scene.glb) for p in o.primitives]
            stats["coverage_navigable"] = round(coverage(grid, primitives, poses, sim_params.sensor.hfov, sim_params.sensor.max_depth), 4)
            stats["navigable_m2"] = round(grid.navigable_area, 2)
        sim.close()
        tmp = args.stats.with_name(args.stats.name + ".tmp")
        tmp.write_text(json.dumps(stats, indent=1))
        os.replace(tmp, args.stats)
        exploration_map(args.map_png, result.explorer.maps, result.trajectory,
                        f"{args.scene}: {stats['steps']} steps, {stats['frames_kept']} frames, coverage {stats.get('coverage_navigable', float('nan')):.1%}")
        log.info("explored %s: %s", args.scene, stats)
    except (cfg.ConfigError, DatasetFormatError, ValueError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
