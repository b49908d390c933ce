"""The pipeline config: loading, validation with defaults, variants, and derived names.

One schema (``config/schemas/config.schema.yaml``) validates the config in Snakemake (``validate``)
and in every stage run on its own. Errors name the offending key.

The config is validated once, where it is loaded (the Snakefile, or a stage run on its own with
``--configfile``); validation fills every default, so the schema is the one place defaults and
ranges are written. A rule hands its job only the keys the job reads (``steps.stages``), as JSON
that :func:`parse_config_json` checks against the schema without filling anything: a key the job
did not receive is an error where it is read, never a silent default.

Variants are named sets of overrides (``variants: {name: {section: {...}}}``) deep-merged over the
base config; ``steps.stages`` decides where a variant's artifacts live.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
from pathlib import Path
from typing import Any

import yaml

REPO_ROOT = Path(__file__).resolve().parent.parent
SCHEMA_PATH = REPO_ROOT / "config" / "schemas" / "config.schema.yaml"
DEFAULT_CONFIG_PATH = REPO_ROOT / "config" / "config.yaml"
BASE_VARIANT = "default"



class ConfigError(ValueError):
    """A config that does not match the schema; the message names the key."""


@functools.lru_cache(maxsize=1)
def _schema() -> dict:
    with open(SCHEMA_PATH) as f:
        return yaml.safe_load(f)


def _defaulting_validator():
    """A Draft 2020-12 validator that fills ``default`` values while it validates."""
    import jsonschema

    base = jsonschema.Draft202012Validator

    def set_defaults(validator, properties, instance, schema):
        if isinstance(instance, dict):
            for name, sub in properties.items():
                if "default" in sub and name not in instance:
                    instance[name] = copy.deepcopy(sub["default"])
        yield from base.VALIDATORS["properties"](validator, properties, instance, schema)

    return jsonschema.validators.extend(base, {"properties": set_defaults})


def _key_path(error) -> str:
    parts = [str(p) for p in error.absolute_path]
    return ".".join(parts) if parts else "(top level)"


def _describe(error) -> str:
    """``key '<path>': <message>``, naming unknown keys by their full dotted path too."""
    text = f"key '{_key_path(error)}': {error.message}"
    if error.validator == "additionalProperties" and isinstance(error.instance, dict):
        known = set(error.schema.get("properties", {}))
        prefix = [str(p) for p in error.absolute_path]
        unknown = [".".join(prefix + [str(k)]) for k in sorted(error.instance, key=str) if k not in known]
        if unknown:
            text += f" (unknown: {', '.join(unknown)})"
    return text


def validate(config: dict, source: str = "config") -> dict:
    """Validate ``config`` in place (filling defaults) and return it; raises ConfigError."""
    validator_cls = _defaulting_validator()
    validator = validator_cls(_schema())
    errors = sorted(validator.iter_errors(config), key=lambda e: list(e.absolute_path))
    if errors:
        lines = [f"{source}: {_describe(e)}" for e in errors[:10]]
        raise ConfigError("invalid config:\n  " + "\n  ".join(lines))
    for name in config.get("variants", {}):
        effective = merge(config, config["variants"][name])
        effective.pop("variants", None)
        inner = sorted(validator_cls(_schema()).iter_errors(effective), key=lambda e: list(e.absolute_path))
        if inner:
            lines = [f"{source}: variant '{name}', {_describe(e)}" for e in inner[:10]]
            raise ConfigError("invalid variant:\n  " + "\n  ".join(lines))
    return config


def merge(base: dict, overrides: dict) -> dict:
    """Deep merge: dicts merge key by key, anything else in ``overrides`` replaces."""
    out = copy.deepcopy(base)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def load(path: Path | str | None = None, overlays: list[Path | str] = ()) -> dict:
    """Load the default config, then each overlay file deep-merged over it, and validate."""
    config: dict = {}
    for p in [path or DEFAULT_CONFIG_PATH, *overlays]:
        with open(p) as f:
            loaded = yaml.safe_load(f) or {}
        if not isinstance(loaded, dict):
            raise ConfigError(f"{p}: the config must be a mapping at the top level")
        config = merge(config, loaded)
    return validate(config, source=str(path or DEFAULT_CONFIG_PATH))


def variant_config(config: dict, variant: str) -> dict:
    """The effective config of a variant (``default`` is the base)."""
    base = {k: v for k, v in config.items() if k != "variants"}
    if variant == BASE_VARIANT:
        return copy.deepcopy(base)
    if variant not in config.get("variants", {}):
        raise ConfigError(f"unknown variant '{variant}'; the config defines {sorted(config.get('variants', {}))}")
    return merge(base, config["variants"][variant])


def parse_config_json(text: str) -> dict:
    """A job's config from ``--config-json`` (``steps.stages.job_config_json``): parsed and checked
    against the schema (types, ranges, unknown keys), with nothing filled in."""
    try:
        config = json.loads(text)
    except json.JSONDecodeError as error:
        raise ConfigError(f"--config-json is not valid JSON: {error}") from error
    if not isinstance(config, dict):
        raise ConfigError("--config-json must be a JSON object")
    return check(config, source="--config-json")


def check(config: dict, source: str = "config") -> dict:
    """Check ``config`` against the schema (types, ranges, unknown keys) without filling defaults;
    absent sections are allowed. Returns it; raises ConfigError naming the key."""
    import jsonschema

    errors = sorted(jsonschema.Draft202012Validator(_schema()).iter_errors(config), key=lambda e: list(e.absolute_path))
    if errors:
        lines = [f"{source}: {_describe(e)}" for e in errors[:10]]
        raise ConfigError("invalid config:\n  " + "\n  ".join(lines))
    return config


# ----------------------------------------------------------------------------- derived names

_BASE62 = "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"


def _digest(*parts: Any) -> int:
    return int.from_bytes(hashlib.sha256(":".join(str(p) for p in parts).encode()).digest()[:16], "big")


def scene_name(config: dict, split: str, index: int) -> str:
    """An HM3D-like 11-character SceneID, a pure function of (dataset, seed, split, index)."""
    value = _digest(config["world"]["scene_dataset"], config["seed"], split, index)
    chars = []
    for _ in range(11):
        value, r = divmod(value, 62)
        chars.append(_BASE62[r])
    return "".join(chars)


def scene_seed(config: dict, split: str, index: int) -> int:
    return _digest("scene-seed", config["world"]["scene_dataset"], config["seed"], split, index) % (2**63)


def scene_names(config: dict, split: str) -> list[str]:
    splits = config["world"]["splits"]
    if split not in splits:
        raise ConfigError(f"unknown split '{split}'; the config defines {sorted(splits)}")
    return [scene_name(config, split, i) for i in range(splits[split]["scenes"])]


def scene_index(config: dict, split: str, name: str) -> int:
    names = scene_names(config, split)
    if name not in names:
        raise ConfigError(f"scene '{name}' is not in split '{split}' of this config")
    return names.index(name)
