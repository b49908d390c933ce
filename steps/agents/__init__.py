"""Agents the episode runner drives: ``reset(episode, observation)`` and ``act(observation) -> Action``.

``make_agent(name, config, context)`` builds one by name for a scene: ``config`` is the validated
config of the navigation job, ``context`` what the agent may use in that scene (its simulator and
the paths of the scene's artifacts from earlier stages: the Gaussian map, instances, match tables,
keyed by name). The oracle uses only the simulator; the GaussNav agent (:mod:`.gaussnav`) reads the
artifacts ``navmap`` (the scene's ``navmap.npz``) and ``goals`` (the grounding stage's goals table)
and the config's ``navigation:`` section; with ``navigation.verify.enabled`` also ``goal_candidates``
(the grounding stage's ranked candidates), ``goal_images`` (the scene's goal images) and the
``matching:`` section (the verifier's extractor and matcher).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..sim.interface import Agent, Simulator
from .gaussnav import GaussNavAgent, GaussNavParams, load_gaussnav_agent
from .oracle import OracleAgent, OracleParams

AGENTS = ("oracle", "gaussnav")
ARTIFACTS = {"oracle": (), "gaussnav": ("navmap", "goals")}  # per-scene artifacts each agent needs
VERIFY_ARTIFACTS = ("goal_candidates", "goal_images")  # and those a verifying GaussNav agent needs too


@dataclass
class AgentContext:
    """What an agent is given in one scene."""

    sim: Simulator
    artifacts: dict[str, Path] = field(default_factory=dict)  # name -> path of a per-scene artifact


def make_agent(name: str, config: dict, context: AgentContext) -> Agent:
    if name == "oracle":
        return OracleAgent(context.sim)
    if name == "gaussnav":
        missing = [k for k in ARTIFACTS[name] if k not in context.artifacts]
        if missing:
            raise ValueError(f"the gaussnav agent needs the artifacts {missing} (--navmap, --goals)")
        params = gaussnav_params(config)
        verifier, observe = None, None
        if params.verify.enabled:
            from ..matching.params import matching_params
            from .verify import GoalVerifier

            absent = [k for k in VERIFY_ARTIFACTS if k not in context.artifacts]
            if absent:
                raise ValueError(f"navigation.verify needs the artifacts {absent} (--goal-candidates, --goal-images)")
            verifier = GoalVerifier(params.verify, matching_params(config), context.artifacts["goal_images"],
                                    int(config.get("seed", 0)))
            sim = context.sim

            def observe():
                return sim.observe(render=True).rgb

        return load_gaussnav_agent(params, context.sim.params, context.artifacts["navmap"], context.artifacts["goals"],
                                   context.artifacts.get("goal_candidates"), verifier, observe)
    raise ValueError(f"unknown agent {name!r}; agents are {AGENTS}")


def gaussnav_params(config: dict) -> GaussNavParams:
    """``GaussNavParams`` from a validated config's ``navigation:`` section."""
    from ..params import ParamsError, build

    if "navigation" not in config:
        raise ParamsError("config has no 'navigation' section (validate the config first: the schema fills it)")
    return build(GaussNavParams, config["navigation"], "navigation")


__all__ = ["AGENTS", "ARTIFACTS", "VERIFY_ARTIFACTS", "AgentContext", "GaussNavAgent", "GaussNavParams", "OracleAgent", "OracleParams",
           "gaussnav_params", "make_agent"]
