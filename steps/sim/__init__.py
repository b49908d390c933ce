"""The task's simulator: one interface (:mod:`.interface`), two backends (:mod:`.builtin`,
:mod:`.habitat`), habitat-lab's metrics (:mod:`.metrics`) and the episode runner (:mod:`.runner`).

    python -m steps.sim --episodes-root DIR --split val --scene-dir DIR --out-metrics CSV
                        --out-trajectories CSV [--scene S] [--agent oracle] [config args]
"""

from .interface import ACTIONS, Action, Agent, AgentState, Observation, SensorParams, Simulator, SimulatorParams
from .params import simulator_params

__all__ = ["ACTIONS", "Action", "Agent", "AgentState", "Observation", "SensorParams", "Simulator", "SimulatorParams",
           "simulator_params"]
