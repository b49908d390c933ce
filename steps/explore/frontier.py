"""Frontier exploration (paper, "Frontier Exploration"): go to the nearest reachable frontier, repeat.

The agent uses only its own RGB-D and pose. Each step it updates its maps
(:class:`steps.explore.occupancy.ExplorationMaps`), finds the frontiers (explored free cells next to
unexplored ones, excluding obstacles), picks the nearest by planning distance (FMM over its
obstacle map dilated by the agent radius), drives towards it with discrete actions, and stops when
no reachable frontier remains or the step budget is spent.

Failures handled:
- a frontier that becomes unreachable or disappears: a new one is chosen every step it is gone;
- collisions: a blocked forward step marks the cells just ahead as obstacles;
- getting stuck (no progress for ``stuck_steps`` steps, or no waypoint): the current goal is
  blacklisted (a disk of ``blacklist_radius``) and another frontier is chosen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..datasets.iin import Episode
from ..geometry import yaw_from_quat
from ..planning.fmm import action_towards, dilate, distance_field, select_waypoint
from ..sim.interface import Action, Observation
from .occupancy import ExplorationMaps, OccupancyParams


@dataclass(frozen=True)
class ExplorerParams:
    occupancy: OccupancyParams
    agent_radius: float  # metres
    obstacle_margin: float  # metres added to the agent radius when planning
    turn_angle: float  # degrees per turn (the simulator's)
    hfov: float  # degrees, the agent camera's (the simulator's)
    max_steps: int  # actions, the step budget of the exploration episode
    min_frontier_cells: int  # frontier clusters smaller than this are noise
    goal_reached: float  # metres; a frontier this close counts as visited
    waypoint_cells: int  # ring radius of the short-term goal
    stuck_steps: int  # steps without 0.1 m of progress before the goal is abandoned
    blacklist_radius: float  # metres around an abandoned goal
    initial_spin: bool  # look all around before the first frontier
    blocked_ahead: tuple[float, float] = (0.20, 0.30)  # metres ahead marked after a collision (a constant, not configured)


class FrontierExplorer:
    """An :class:`steps.sim.interface.Agent` that explores and finally calls STOP."""

    uses_observations = True

    def __init__(self, params: ExplorerParams):
        self.params = params
        self.maps: ExplorationMaps | None = None
        self.goal_cell: tuple[int, int] | None = None
        self.blacklist: np.ndarray | None = None
        self.trajectory: list[np.ndarray] = []
        self.collisions = 0
        self.goals_abandoned = 0
        self.finished_reason = ""
        self._spin_left = 0
        self._last_action: str | None = None
        self._progress_anchor: tuple[np.ndarray, int] | None = None
        self._steps = 0

    # -- Agent protocol --------------------------------------------------------------------
    def reset(self, episode: Episode | None, observation: Observation) -> None:
        p = self.params
        position = observation.state.position
        self.maps = ExplorationMaps(p.occupancy, position, floor_height=float(position[1]))
        self.blacklist = np.zeros(self.maps.frame.shape, bool)
        self.goal_cell = None
        self.trajectory = []
        self.collisions = 0
        self.goals_abandoned = 0
        self.finished_reason = ""
        self._spin_left = int(round(360.0 / p.turn_angle)) if p.initial_spin else 0
        self._last_action = None
        self._progress_anchor = None
        self._steps = 0

    def act(self, observation: Observation) -> str:
        action = self._decide(observation)
        self._last_action = action
        self._steps += 1
        return action

    # -- internals ---------------------------------------------------------------------------
    def _decide(self, obs: Observation) -> str:
        p = self.params
        maps = self.maps
        assert maps is not None and self.blacklist is not None
        position = obs.state.position
        yaw = yaw_from_quat(obs.state.rotation)
        self.trajectory.append(np.array(position))
        if obs.collided and self._last_action == Action.MOVE_FORWARD.label:
            self.collisions += 1
            maps.mark_blocked_ahead(position, yaw, p.blocked_ahead[0], p.blocked_ahead[1], p.agent_radius)
        if obs.depth is not None:
            maps.update(obs.depth, obs.camera_pose, p.hfov)
        maps.mark_visited(position)
        if self._steps >= p.max_steps - 1:
            self.finished_reason = "step budget"
            return Action.STOP.label
        if self._spin_left > 0:
            self._spin_left -= 1
            return Action.TURN_LEFT.label

        row, col = maps.frame.world_to_cell(position[0], position[2])
        agent_cell = (int(row), int(col))
        window, offset = self._window(agent_cell)
        traversible = ~dilate(maps.obstacles[window], (p.agent_radius + p.obstacle_margin) / maps.params.cell)
        local_agent = (agent_cell[0] - offset[0], agent_cell[1] - offset[1])
        # The agent stands where it stands: free its own footprint from the planning dilation.
        around = np.zeros(traversible.shape, np.uint8)
        cv2.circle(around, (local_agent[1], local_agent[0]), int(round((p.agent_radius + p.obstacle_margin) / maps.params.cell)), 1, -1)
        traversible |= around.astype(bool) & ~maps.obstacles[window]
        traversible[local_agent] = True
        for _ in range(3):  # choose, and if stuck, abandon and choose again
            goal = self._choose_goal(traversible, local_agent, window, offset)
            if goal is None:
                self.finished_reason = "no reachable frontier"
                return Action.STOP.label
            goal_mask = np.zeros(traversible.shape, bool)
            cv2.circle(goal_mask.view(np.uint8), (goal[1], goal[0]), 2, 1, -1)
            field_to_goal = distance_field(traversible, goal_mask, maps.params.cell)
            waypoint = select_waypoint(field_to_goal, traversible, local_agent, p.waypoint_cells)
            if waypoint is not None and not self._stuck(position):
                return action_towards(yaw, local_agent, waypoint, p.turn_angle)
            self._abandon(goal, offset)
        self.finished_reason = "stuck"
        return Action.STOP.label

    def _window(self, agent_cell: tuple[int, int]) -> tuple[tuple[slice, slice], tuple[int, int]]:
        """The explored part of the map plus a margin (FMM on the whole map would be slow)."""
        maps = self.maps
        rows, cols = np.nonzero(maps.explored)
        margin = int(1.5 / maps.params.cell)
        r0 = max(0, min(rows.min(), agent_cell[0]) - margin)
        r1 = min(maps.frame.shape[0], max(rows.max(), agent_cell[0]) + margin + 1)
        c0 = max(0, min(cols.min(), agent_cell[1]) - margin)
        c1 = min(maps.frame.shape[1], max(cols.max(), agent_cell[1]) + margin + 1)
        return (slice(r0, r1), slice(c0, c1)), (r0, c0)

    def frontier_mask(self, window=None) -> np.ndarray:
        """Explored free cells 4-adjacent to unexplored cells, in clusters of useful size."""
        maps = self.maps
        window = window or (slice(None), slice(None))
        explored = maps.explored[window]
        obstacles = maps.obstacles[window]
        free = explored & ~dilate(obstacles, 1.0)
        free = cv2.morphologyEx(free.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((5, 5), np.uint8)).astype(bool) & ~obstacles
        unknown = ~explored
        touching = np.zeros_like(unknown)
        touching[1:] |= unknown[:-1]
        touching[:-1] |= unknown[1:]
        touching[:, 1:] |= unknown[:, :-1]
        touching[:, :-1] |= unknown[:, 1:]
        frontier = free & touching & ~self.blacklist[window]
        count, labels, stats, _ = cv2.connectedComponentsWithStats(frontier.astype(np.uint8), connectivity=8)
        keep = np.zeros(count, bool)
        keep[1:] = stats[1:, cv2.CC_STAT_AREA] >= self.params.min_frontier_cells
        return keep[labels]

    def _choose_goal(self, traversible, local_agent, window, offset) -> tuple[int, int] | None:
        maps = self.maps
        frontier = self.frontier_mask(window)
        if self.goal_cell is not None:
            g = (self.goal_cell[0] - offset[0], self.goal_cell[1] - offset[1])
            inside = 0 <= g[0] < frontier.shape[0] and 0 <= g[1] < frontier.shape[1]
            near = inside and frontier[max(0, g[0] - 2) : g[0] + 3, max(0, g[1] - 2) : g[1] + 3].any()
            far = math.hypot(g[0] - local_agent[0], g[1] - local_agent[1]) * maps.params.cell > self.params.goal_reached
            if near and far:
                return g
        if not frontier.any():
            return None
        agent_mask = np.zeros(traversible.shape, bool)
        agent_mask[local_agent] = True
        from_agent = distance_field(traversible, agent_mask, maps.params.cell)
        reachable = frontier & np.isfinite(from_agent)
        too_close = from_agent < self.params.goal_reached
        candidates = reachable & ~too_close
        if not candidates.any():
            candidates = reachable
        if not candidates.any():
            return None
        values = np.where(candidates, from_agent, np.inf)
        r, c = np.unravel_index(int(np.argmin(values)), values.shape)
        self.goal_cell = (int(r) + offset[0], int(c) + offset[1])
        self._progress_anchor = None
        return int(r), int(c)

    def _stuck(self, position: np.ndarray) -> bool:
        if self._progress_anchor is None or np.linalg.norm(position - self._progress_anchor[0]) > 0.1:
            self._progress_anchor = (np.array(position), self._steps)
            return False
        return self._steps - self._progress_anchor[1] > self.params.stuck_steps

    def _abandon(self, local_goal: tuple[int, int], offset: tuple[int, int]) -> None:
        maps = self.maps
        g = (local_goal[0] + offset[0], local_goal[1] + offset[1])
        radius = int(round(self.params.blacklist_radius / maps.params.cell))
        cv2.circle(self.blacklist.view(np.uint8), (g[1], g[0]), radius, 1, -1)
        self.goal_cell = None
        self._progress_anchor = None
        self.goals_abandoned += 1
