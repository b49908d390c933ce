"""One builder for every stage's typed parameters, filled from the validated config.

Defaults and ranges live in the schema alone (``config/schemas/config.schema.yaml``): the config a
stage receives has been validated with defaults filled (:func:`steps.config.validate`), so the
dataclasses here only give the values types and names. :func:`build` converts a config section
into a (nested) frozen dataclass by its field annotations: nested dataclasses from mappings,
tuples from lists, floats from integers. A key the dataclass does not know, or a field the section
lacks, is an error naming the key's path; such an error means schema and dataclass disagree.
"""

from __future__ import annotations

import dataclasses
import typing
from typing import Any, TypeVar

T = TypeVar("T")


class ParamsError(ValueError):
    """A config section that does not fit its parameter dataclass; names the key."""


def _convert(tp: Any, value: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ParamsError(f"config key '{where}' must be a mapping, not {type(value).__name__}")
        return build(tp, value, where)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ParamsError(f"config key '{where}' must be a list, not {type(value).__name__}")
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{where}[{i}]") for i, v in enumerate(value))
        if len(args) != len(value):
            raise ParamsError(f"config key '{where}' must have {len(args)} items, not {len(value)}")
        return tuple(_convert(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if tp is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def build(cls: type[T], section: dict[str, Any] | None, where: str) -> T:
    """``cls`` (a dataclass) from the validated config mapping ``section`` found at key ``where``."""
    section = dict(section or {})
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(section) - set(fields))
    if unknown:
        raise ParamsError(f"config key '{where}.{unknown[0]}' is not a parameter of {cls.__name__} "
                          f"(known: {sorted(fields)})")
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        if name in section:
            kwargs[name] = _convert(hints[name], section[name], f"{where}.{name}")
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ParamsError(f"config key '{where}.{name}' is missing (validate the config first: "
                              "the schema fills every default)")
    return cls(**kwargs)


def as_dict(params: Any) -> dict:
    """Plain-JSON form of a parameter dataclass (stored beside artifacts)."""
    return dataclasses.asdict(params)
