"""The task's simulator: one interface (:mod:`.interface`), two backends (:mod:`.builtin`,
:mod:`.habitat`) and habitat-lab's metrics (:mod:`.metrics`). The episode runner that drives an
agent in it is the navigation stage (:mod:`steps.navigation`)."""

from .interface import ACTIONS, Action, Agent, AgentState, Observation, SensorParams, Simulator, SimulatorParams
from .params import simulator_params

__all__ = ["ACTIONS", "Action", "Agent", "AgentState", "Observation", "SensorParams", "Simulator", "SimulatorParams",
           "simulator_params"]
