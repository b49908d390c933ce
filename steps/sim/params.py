"""Typed simulator hyper-parameters from the validated config.

Reads the top-level ``simulator:`` section (every key optional: the dataclass defaults are IIN v3's)
and the agent's body from ``agent:``. See docs/simulator.md for the YAML block.
"""

from __future__ import annotations

from dataclasses import fields

from .interface import HabitatParams, SensorParams, SimulatorParams


_FROM_AGENT_SECTION = ("agent_radius", "agent_height", "sensor_height", "sensor", "habitat")


def _pick(cls, section: dict, where: str, exclude: tuple[str, ...] = ()) -> dict:
    names = {f.name for f in fields(cls)} - set(exclude)
    unknown = sorted(set(section) - names)
    if unknown:
        raise ValueError(f"config key(s) {[f'{where}.{k}' for k in unknown]} are not simulator settings")
    return {k: v for k, v in section.items() if k in names}


def simulator_params(config: dict) -> SimulatorParams:
    """SimulatorParams from ``config['simulator']`` (absent keys take their defaults) and ``config['agent']``."""
    section = dict(config.get("simulator") or {})
    sensor = SensorParams(**_pick(SensorParams, dict(section.pop("sensor", None) or {}), "simulator.sensor"))
    habitat = HabitatParams(**_pick(HabitatParams, dict(section.pop("habitat", None) or {}), "simulator.habitat"))
    agent = config.get("agent") or {}
    body = {}
    if "radius" in agent:
        body["agent_radius"] = float(agent["radius"])
    if "height" in agent:
        body["agent_height"] = float(agent["height"])
    if "sensor_height" in agent:
        body["sensor_height"] = float(agent["sensor_height"])
    top = _pick(SimulatorParams, section, "simulator", exclude=_FROM_AGENT_SECTION)
    return SimulatorParams(sensor=sensor, habitat=habitat, **body, **top)
