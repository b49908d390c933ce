"""The matching stage: feature stores, then the per-scene match tables (docs/matching.md).

    python -m steps.matching features --images renders.h5|goal_images.h5 --kind renders|goals \\
        --out features.h5 [--extractor disk|sift] [--config-json JSON | --configfile YAML...] [--log FILE]
    python -m steps.matching match --goal-images goal_images.h5 --instances instances.h5 \\
        [--goal-features GF --renders renders.h5 --render-features RF] [--predictions goal_predictions.csv] \\
        [--oracle-table T] [--gaussians gaussians.pt] --out-matches matches.csv --out-selections selections.csv \\
        [--summary summary.json] [--figure matches.png] [--config-json JSON | --configfile YAML...] [--log FILE]

``features`` reads ``matching.features`` (and ``matching.matcher`` when ``--extractor`` is not given);
``match`` reads ``seed`` and ``matching``. ``--matching-json`` deep-merges overrides over the
section. ``--predictions`` is required with ``matching.use_classifier`` and refused without it
(every instance is then a candidate). The oracle table is read by the ``oracle`` matcher only
(evaluation). ``--gaussians`` (the map) is required with ``matching.localize.enabled`` and a
feature matcher, and refused otherwise. Exit status 2 on bad inputs or config; nothing is written then.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import config as cfg
from ..cli import add_config_arguments, apply_overrides, resolve_config, setup_logging
from ..instances import InstancesFileError
from ..params import ParamsError
from .feature_store import FeatureFileError
from .inputs import MatchingInputError
from .params import MATCHER_EXTRACTOR, feature_params, matching_device, matching_params
from .run import MatchInputs, MatchOutputs, extract_features, match_scene
from .weights import WeightsError

ERRORS = (cfg.ConfigError, ParamsError, MatchingInputError, FeatureFileError, InstancesFileError, WeightsError,
          ValueError, FileNotFoundError)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m steps.matching", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    f = sub.add_parser("features", help="local features of every image of a renders / goal images file")
    f.add_argument("--images", type=Path, required=True, help="renders.h5 or goal_images.h5")
    f.add_argument("--kind", choices=("renders", "goals"), required=True)
    f.add_argument("--out", type=Path, required=True, help="feature store to write")
    f.add_argument("--extractor", choices=("disk", "sift"),
                   help="default: the one matching.matcher needs (disk_lightglue: disk, sift: sift)")
    m = sub.add_parser("match", help="match tables of one scene")
    m.add_argument("--goal-images", type=Path, required=True, help="goal_images.h5 (goal table, episodes)")
    m.add_argument("--instances", type=Path, required=True, help="instances.h5 (instance categories)")
    m.add_argument("--goal-features", type=Path, help="feature store of the goal images")
    m.add_argument("--renders", type=Path, help="renders.h5 (the instance of each render)")
    m.add_argument("--render-features", type=Path, help="feature store of the renders")
    m.add_argument("--predictions", type=Path, help="goal_predictions.csv; without it every instance is a candidate")
    m.add_argument("--oracle-table", type=Path, help="evaluation only, oracle matcher: goal_object_id -> instance CSV")
    m.add_argument("--gaussians", type=Path, help="gaussians.pt, the scene's map (matching.localize)")
    m.add_argument("--out-matches", type=Path, required=True)
    m.add_argument("--out-selections", type=Path, required=True)
    m.add_argument("--summary", type=Path, help="JSON of timings and counts")
    m.add_argument("--figure", type=Path, help="PNG of the first episodes' goal and best renders")
    for p in (f, m):
        p.add_argument("--matching-json", help="overrides of the matching section, as JSON")
        add_config_arguments(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    log = setup_logging(args.log)
    try:
        config = apply_overrides(resolve_config(args), "matching", args.matching_json, "--matching-json")
        if args.command == "features":
            params = feature_params(config)
            extractor = args.extractor
            if extractor is None:
                matcher = config.get("matching", {}).get("matcher")
                extractor = MATCHER_EXTRACTOR.get(matcher) if matcher else None
                if extractor is None:
                    raise ParamsError(f"--extractor is needed: matcher {matcher!r} names no feature extractor")
            stage_config = {"matching": {"features": config["matching"]["features"]}}
            extract_features(args.images, args.kind, extractor, params, args.out, stage_config, matching_device(config))
        else:
            params = matching_params(config)
            if "seed" not in config:
                raise ParamsError("config key 'seed' is missing (the match step reads seed and matching)")
            stage_config = {k: config[k] for k in ("seed", "matching") if k in config}
            inputs = MatchInputs(args.goal_images, args.instances, args.renders, args.goal_features,
                                 args.render_features, args.predictions, args.oracle_table, args.gaussians)
            match_scene(inputs, params, MatchOutputs(args.out_matches, args.out_selections, args.summary, args.figure),
                        int(config["seed"]), stage_config)
    except ERRORS as error:
        log.error("%s", error)
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
