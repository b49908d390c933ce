"""Typed simulator hyper-parameters from the validated config (defaults: the schema).

Reads the top-level ``simulator:`` section and the agent's body from ``agent:``. See
docs/simulator.md for the YAML block.
"""

from __future__ import annotations

from ..params import build
from .interface import SimulatorParams


def simulator_params(config: dict) -> SimulatorParams:
    """SimulatorParams from the validated config's ``simulator`` and ``agent`` sections."""
    agent = config["agent"]
    body = {"agent_radius": agent["radius"], "agent_height": agent["height"], "sensor_height": agent["sensor_height"]}
    return build(SimulatorParams, {**config["simulator"], **body}, "simulator")
