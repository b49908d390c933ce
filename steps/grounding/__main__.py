"""The grounding stage: match selections + instances + map -> goals.csv (one grounded goal per episode).

    python -m steps.grounding --episodes results/world/episodes/val/content/<SceneID>.json.gz \\
        --selections results/val/<SceneID>/<variant>/selections.csv \\
        --instances results/val/<SceneID>/<variant>/instances.h5 \\
        --checkpoint results/val/<SceneID>/<variant>/gaussians.pt \\
        --out results/val/<SceneID>/<variant>/goals.csv \\
        [--out-candidates results/val/<SceneID>/<variant>/goal_candidates.csv] \\
        [--observations results/val/<SceneID>/observations.h5 --truth .../instances_truth.csv] \\
        [--config-json JSON | --configfile YAML...] [--log FILE]

Reads the ``grounding:`` config section. ``--observations`` (the store's true object boxes) and
``--truth`` (each instance's dominant true object) are evaluation only: they fill the table's
evaluation columns and, with ``grounding.source: oracle_goal``, give the true box as the goal.
Exit status 2 on bad inputs or config; nothing is written then.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import config as cfg
from ..cli import add_config_arguments, resolve_config, setup_logging
from ..datasets.iin import DatasetFormatError, read_scene_episodes
from ..explore.store import ObservationFileError, ObservationReader
from ..instances.store import InstancesFileError, read_instances
from ..mapping.checkpoint import CheckpointError, load_checkpoint
from ..params import ParamsError, build
from .params import GroundingParams
from .run import ground_candidates, ground_episodes, read_selections, read_truth
from .table import write_candidates, write_goals


def grounding_params(config: dict) -> GroundingParams:
    if "grounding" not in config:
        raise ParamsError("config has no 'grounding' section (validate the config first: the schema fills it)")
    return build(GroundingParams, config["grounding"], "grounding")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m steps.grounding", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=Path, required=True, help="the scene's episode content file")
    parser.add_argument("--selections", type=Path, required=True, help="the match stage's selections.csv")
    parser.add_argument("--instances", type=Path, required=True, help="instances.h5 of the map")
    parser.add_argument("--checkpoint", type=Path, required=True, help="the map's gaussians.pt (member centres)")
    parser.add_argument("--out", type=Path, required=True, help="goals.csv to write")
    parser.add_argument("--out-candidates", type=Path, help="goal_candidates.csv to write (grounding.candidates per episode)")
    parser.add_argument("--observations", type=Path, help="evaluation / oracle_goal: the store's true object boxes")
    parser.add_argument("--truth", type=Path, help="evaluation: instances_truth.csv")
    add_config_arguments(parser)
    args = parser.parse_args(argv)
    log = setup_logging(args.log)
    try:
        params = grounding_params(resolve_config(args))
        if params.source == "oracle_goal" and args.observations is None:
            raise ValueError("grounding.source 'oracle_goal' needs --observations (the true object boxes)")
        episodes = read_scene_episodes(args.episodes).episodes
        selections = read_selections(args.selections)
        instances = read_instances(args.instances)
        means = load_checkpoint(args.checkpoint).means.detach().double().cpu().numpy()  # [N, 3]
        members = {inst.id: means[inst.members] for inst in instances.instances}
        categories = {inst.id: inst.category for inst in instances.instances}
        true_boxes = None
        if args.observations is not None:
            with ObservationReader(args.observations) as reader:
                true_boxes = reader.true_object_boxes()
        truth = read_truth(args.truth) if args.truth is not None else None
        rows = ground_episodes(episodes, selections, members, categories, params, true_boxes, truth)
        candidates = None
        if args.out_candidates is not None:
            candidates = ground_candidates(episodes, selections, members, categories, params, true_boxes)
        write_goals(args.out, rows)
        if candidates is not None:
            write_candidates(args.out_candidates, candidates)
    except (cfg.ConfigError, ParamsError, DatasetFormatError, ObservationFileError, InstancesFileError,
            CheckpointError, ValueError, FileNotFoundError) as error:
        log.error("%s", error)
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
