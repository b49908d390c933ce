"""Agents the episode runner drives: ``reset(episode, observation)`` and ``act(observation) -> Action``.

``make_agent(name, sim)`` builds one by name for the command line; agents that need the simulator
(the oracle) take it at construction, one per scene.
"""

from __future__ import annotations

from ..sim.interface import Agent, Simulator
from .oracle import OracleAgent, OracleParams

AGENTS = ("oracle",)


def make_agent(name: str, sim: Simulator) -> Agent:
    if name == "oracle":
        return OracleAgent(sim)
    raise ValueError(f"unknown agent {name!r}; agents are {AGENTS}")


__all__ = ["AGENTS", "OracleAgent", "OracleParams", "make_agent"]
