"""Shared command-line plumbing of the stages: config arguments and logging."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from . import config as cfg


def add_config_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--config-json", help="the stage's config as JSON (what the Snakemake rule passes)")
    group.add_argument("--configfile", type=Path, nargs="+",
                       help="YAML config files, later ones merged over earlier ones (default: config/config.yaml)")
    parser.add_argument("--variant", default=cfg.BASE_VARIANT, help="variant of the config to run (with --configfile)")
    parser.add_argument("--log", type=Path, help="also write the log to this file")


def resolve_config(args: argparse.Namespace) -> dict:
    """The validated effective config from ``--config-json`` or ``--configfile``/``--variant``."""
    if args.config_json is not None:
        return cfg.parse_config_json(args.config_json)
    files = list(args.configfile or [cfg.DEFAULT_CONFIG_PATH])
    loaded = cfg.load(files[0], files[1:])
    return cfg.variant_config(loaded, args.variant)


def apply_overrides(config: dict, section: str, text: str | None, flag: str) -> dict:
    """``config`` with the JSON object ``text`` (a stage's ``--<section>-json`` option) deep-merged
    over its ``section``, checked against the schema like any config; ``config`` itself if no text."""
    if not text:
        return config
    try:
        overrides = json.loads(text)
    except json.JSONDecodeError as error:
        raise cfg.ConfigError(f"{flag} is not valid JSON: {error}") from error
    if not isinstance(overrides, dict):
        raise cfg.ConfigError(f"{flag} must be a JSON object")
    return cfg.check(cfg.merge(config, {section: overrides}), source=flag)


def setup_logging(log_path: Path | None) -> logging.Logger:
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    if log_path is not None:
        log_path.parent.mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(log_path, mode="w"))
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s", handlers=handlers, force=True)
    return logging.getLogger("steps")
