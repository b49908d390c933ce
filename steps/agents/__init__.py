"""Agents the episode runner drives: ``reset(episode, observation)`` and ``act(observation) -> Action``.

``make_agent(name, config, context)`` builds one by name for a scene: ``config`` is the validated
config of the navigation job, ``context`` what the agent may use in that scene (its simulator and
the paths of the scene's artifacts from earlier stages: the Gaussian map, instances, match tables,
keyed by name). The oracle uses only the simulator; the GaussNav agent will read the artifacts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..sim.interface import Agent, Simulator
from .oracle import OracleAgent, OracleParams

AGENTS = ("oracle",)


@dataclass
class AgentContext:
    """What an agent is given in one scene."""

    sim: Simulator
    artifacts: dict[str, Path] = field(default_factory=dict)  # name -> path of a per-scene artifact


def make_agent(name: str, config: dict, context: AgentContext) -> Agent:
    if name == "oracle":
        return OracleAgent(context.sim)
    raise ValueError(f"unknown agent {name!r}; agents are {AGENTS}")


__all__ = ["AGENTS", "AgentContext", "OracleAgent", "OracleParams", "make_agent"]
