"""The mapping stage: observations HDF5 -> Semantic Gaussian checkpoint, PLY, quality table and figure.

    python -m steps.mapping --observations results/val/<SceneID>/observations.h5 \\
        --out-checkpoint results/val/<SceneID>/<variant>/gaussians.pt --out-ply .../gaussians.ply \\
        --quality-csv .../map_quality.csv --quality-png .../map_quality.png [--stats-json ...] \\
        [--config-json JSON | --configfile YAML... --variant NAME] [--mapping-json JSON] [--log FILE]

Reads the ``seed`` and the ``mapping:`` config section (defaults in the schema);
``--mapping-json`` deep-merges overrides over it (quick experiments, tests), checked by the schema. Exit status 2 on bad inputs or config,
3 when the optimisation diverged (no output is written then).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import config as cfg
from ..cli import add_config_arguments, apply_overrides, resolve_config, setup_logging
from ..explore.store import ObservationFileError
from .construct import MappingDivergedError
from .params import mapping_params
from .run import Outputs, build_map


def set_threads(n: int) -> None:
    import numba
    import torch

    torch.set_num_threads(n)
    numba.set_num_threads(max(1, min(n, numba.config.NUMBA_NUM_THREADS)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m steps.mapping", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--observations", type=Path, required=True)
    parser.add_argument("--out-checkpoint", type=Path, required=True)
    parser.add_argument("--out-ply", type=Path)
    parser.add_argument("--quality-csv", type=Path)
    parser.add_argument("--quality-png", type=Path)
    parser.add_argument("--stats-json", type=Path)
    parser.add_argument("--mapping-json", help="overrides of the mapping section, as JSON")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--threads", type=int, help="CPU threads of PyTorch and Numba (default: all)")
    add_config_arguments(parser)
    args = parser.parse_args(argv)
    log = setup_logging(args.log)
    if args.threads:
        set_threads(args.threads)
    try:
        config = apply_overrides(resolve_config(args), "mapping", args.mapping_json, "--mapping-json")
        params = mapping_params(config)
        stage_config = {k: config[k] for k in config if k != "variants"}
        build_map(args.observations, params,
                  Outputs(args.out_checkpoint, args.out_ply, args.quality_csv, args.quality_png, args.stats_json),
                  stage_config=stage_config, master_seed=int(config.get("seed", 0)),
                  progress=not args.no_progress)
    except MappingDivergedError as error:
        log.error("%s", error)
        print(f"error: {error}", file=sys.stderr)
        return 3
    except (cfg.ConfigError, ObservationFileError, ValueError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
