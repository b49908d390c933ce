"""Frontier exploration (paper, "Frontier Exploration"): go to the nearest reachable frontier, repeat.

The agent uses only its own RGB-D and pose. Each step it updates its maps
(:class:`steps.explore.occupancy.ExplorationMaps`), finds the frontiers (explored free cells next to
unexplored ones, excluding obstacles), picks the nearest by planning distance (FMM over its
obstacle map dilated by the agent radius), drives towards it with discrete actions, and stops when
no reachable frontier remains or the step budget is spent.

Failures handled:
- a frontier that becomes unreachable or disappears: a new one is chosen every step it is gone;
- paths keep to the middle of gaps: the plan to a frontier is a travel time that slows down within
  ``COMFORT`` metres (beyond the agent radius) of mapped obstacles;
- collisions: a blocked forward step marks the cells just ahead as obstacles, and a heading that
  bumped without moving at a cell is not taken there again;
- getting stuck (no progress for ``stuck_steps`` steps, a loop that keeps every position of the last
  ``LOOP_STEPS`` steps within ``LOOP_RADIUS`` of the agent, as when two cells' plans send the agent
  back and forth between them, or no waypoint): the current goal is
  blacklisted (a disk of ``blacklist_radius``) and another frontier is chosen; when the agent made
  no progress it first backs out (for at most ``ESCAPE_STEPS`` steps), so that a spot it cannot
  leave forwards (a narrow gap between pieces of furniture it keeps bumping into) does not
  blacklist every frontier in turn. ``escape: backtrack`` plans on its map to the point
  ``ESCAPE_BACK`` metres of travelled path back; ``escape: retrace`` steps back through the
  positions it passed, loops cut out, to the latest one ``ESCAPE_BACK`` metres away in a straight
  line (a pocket it squeezed into through a gap its dilated map closes, or after a back-and-forth
  that travelled far without getting away, it leaves the way it came);
- tight spots: where the obstacle map dilated by the agent radius and ``obstacle_margin`` leaves no
  frontier reachable, planning tries the agent radius alone, then ``TIGHT_CLEARANCE`` of it (the
  map's obstacle cells are coarser than the gaps the agent fits through), for any frontier when
  the agent is in a pocket (under ``TRAPPED_M2`` reachable) and else, at the agent radius, only
  for frontiers of ``DOOR_FRONTIER_CELLS`` or more (a doorway's width, not a sliver of floor behind
  furniture); exploration ends only when no frontier is reachable even at the tightest clearance
  (a room behind a gap the map narrowed is not given up while the agent may fit); the cells the
  agent's centre has passed always count as traversable, and a heading that bumped without moving
  at a cell is not taken there again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
from scipy import ndimage

from ..datasets.iin import Episode
from ..geometry import yaw_from_quat
from ..planning.fmm import action_towards, dilate, distance_field, heading_error, select_waypoint
from ..sim.interface import Action, Observation
from .occupancy import ExplorationMaps, OccupancyParams

ESCAPE_BACK = 0.75  # metres a stuck agent backs out: of travelled path (backtrack), in a straight line (retrace)
ESCAPE_STEPS = 24  # actions an escape may take
ROUTE_SAME = 0.05  # metres: path positions this close are one point of the escape route
ROUTE_REACHED = 0.1  # metres: an escape route point this near is reached
TIGHT_CLEARANCE = 0.5  # share of the agent radius the last planning attempt keeps from mapped obstacles
TRAPPED_M2 = 6.0  # the agent counts as in a pocket when less floor than this is reachable at its radius
DOOR_FRONTIER_CELLS = 10  # out of a pocket, a plan at the agent radius goes only to frontiers at least this long (0.5 m: a doorway)
COMFORT = 0.15  # metres beyond the agent radius within which paths to a frontier slow down near obstacles
MIN_SPEED = 0.25  # the slowest share of speed there (right at an obstacle)
LOOP_STEPS = 40  # steps of the loop test's window (a spin in place takes 12 at 30 degrees a turn)
LOOP_RADIUS = 0.3  # metres; staying this near for LOOP_STEPS steps is no progress, however it moves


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
    escape: Literal["backtrack", "retrace"]  # how a stuck agent backs out (module docstring)
    blocked_ahead: tuple[float, float] = (0.20, 0.30)  # metres ahead marked after a collision (a constant, not configured)


def _downhill_neighbour(field: np.ndarray, cell: tuple[int, int]) -> tuple[int, int] | None:
    """The 8-neighbour of ``cell`` with the lowest finite distance below the cell's own (a waypoint
    when no cell of the waypoint ring is in a straight, clear line: a path hugging obstacles)."""
    r0, c0 = cell
    best, best_value = None, field[r0, c0]
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            r, c = r0 + dr, c0 + dc
            if (dr or dc) and 0 <= r < field.shape[0] and 0 <= c < field.shape[1] and field[r, c] < best_value - 1e-9:
                best, best_value = (r, c), field[r, c]
    return best


def _yaw_key(yaw: float) -> int:
    """A heading as a dictionary key: tenths of a degree in [0, 3600)."""
    return int(round(math.degrees(yaw) * 10)) % 3600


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
        # (map cell to back out to | positions to retrace, steps left), by params.escape
        self._escape: tuple[tuple[int, int] | list[np.ndarray], int] | None = None
        self._blocked: dict[tuple[int, int], set[int]] = {}  # map cell -> headings (yaw keys) that bumped there
        self._loop_from = 0  # trajectory index where the loop test's window may begin (the last abandon)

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
        self._escape = None
        self._blocked = {}
        self._loop_from = 0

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
            if len(self.trajectory) > 1 and np.linalg.norm(self.trajectory[-1] - self.trajectory[-2]) < 0.02:
                # Not a step further: this heading is blocked here; _towards will not repeat it.
                row, col = maps.frame.world_to_cell(position[0], position[2])
                self._blocked.setdefault((int(row), int(col)), set()).add(_yaw_key(yaw))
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
        local_agent = (agent_cell[0] - offset[0], agent_cell[1] - offset[1])
        if self._escape is not None:
            action = self._escape_step(yaw, window, offset, agent_cell, local_agent)
            if action is not None:
                return action
        for _ in range(3):  # choose, and if stuck, abandon and choose again
            # Plan with the full obstacle margin; where that leaves the frontier unreachable (the
            # agent in a tight spot between furniture, a gap narrowed by the map's coarse obstacle
            # cells), plan with the agent's radius alone, and last with a share of it.
            # The tighter plans are for getting out of a pocket, or to a large frontier (a room behind a
            # gap the map narrowed), not for chasing slivers of floor behind furniture.
            plan, trapped = None, None
            for level, clearance in enumerate((p.agent_radius + p.obstacle_margin, p.agent_radius,
                                               TIGHT_CLEARANCE * p.agent_radius)):
                traversible = self._traversible(window, local_agent, clearance)
                if level == 1:
                    trapped = self._reachable_area(traversible, local_agent) < TRAPPED_M2
                goal = self._choose_goal(traversible, local_agent, window, offset,
                                         DOOR_FRONTIER_CELLS if level == 1 and not trapped else None)
                if goal is None:
                    continue
                goal_mask = np.zeros(traversible.shape, bool)
                cv2.circle(goal_mask.view(np.uint8), (goal[1], goal[0]), 2, 1, -1)
                plan = goal, traversible, self._centred_field(traversible, goal_mask, window)
                if np.isfinite(plan[2][local_agent]):
                    break
            if plan is None:
                self.finished_reason = "no reachable frontier"
                return Action.STOP.label
            goal, traversible, field_to_goal = plan
            waypoint = select_waypoint(field_to_goal, traversible, local_agent, p.waypoint_cells)
            if waypoint is None:
                waypoint = _downhill_neighbour(field_to_goal, local_agent)
            stuck = waypoint is not None and self._stuck(position)
            if waypoint is not None and not stuck:
                return self._towards(yaw, agent_cell, local_agent, waypoint)
            self._abandon(goal, offset)
            if stuck and self._start_escape():
                action = self._escape_step(yaw, window, offset, agent_cell, local_agent)
                if action is not None:
                    return action
        self.finished_reason = "stuck"
        return Action.STOP.label

    def _centred_field(self, traversible: np.ndarray, goal: np.ndarray, window) -> np.ndarray:
        """Travel time [h, w] to ``goal`` over ``traversible`` where moving within ``COMFORT`` metres
        of a mapped obstacle is slower (down to ``MIN_SPEED``): paths keep to the middle of
        gaps, where discrete steps do not bump. inf where unreachable (as :func:`distance_field`)."""
        import skfmm

        cell = self.maps.params.cell
        field = distance_field(traversible, goal, cell)  # the reachable set, and the fallback
        reachable = np.isfinite(field)
        if not goal.any() or reachable.sum() <= goal.sum():
            return field
        clearance = ndimage.distance_transform_edt(~self.maps.obstacles[window]) * cell
        speed = np.clip(clearance / (self.params.agent_radius + COMFORT), MIN_SPEED, 1.0)
        phi = np.ma.MaskedArray(np.where(goal, -1.0, 1.0), mask=~reachable)
        try:
            time = skfmm.travel_time(phi, speed, dx=cell)
        except ValueError:
            return field
        values = np.asarray(time.filled(np.inf), np.float64)
        values[goal] = 0.0
        values[~reachable | np.ma.getmaskarray(time) & ~goal] = np.inf
        return values

    def _reachable_area(self, traversible: np.ndarray, local_agent: tuple[int, int]) -> float:
        """m^2 of ``traversible`` connected to the agent's cell."""
        labels, _ = ndimage.label(traversible)
        return float((labels == labels[local_agent]).sum()) * self.maps.params.cell ** 2

    def _traversible(self, window, local_agent: tuple[int, int], clearance: float) -> np.ndarray:
        """bool [h, w]: window cells at least ``clearance`` metres from the obstacle map, the agent's
        own footprint (it stands where it stands) and the path its centre has taken (it came that
        way: a pocket among furniture, which the dilated map closes, stays open behind it)."""
        maps = self.maps
        obstacles = maps.obstacles[window]
        traversible = ~dilate(obstacles, clearance / maps.params.cell)
        around = np.zeros(traversible.shape, np.uint8)
        cv2.circle(around, (local_agent[1], local_agent[0]), int(round(clearance / maps.params.cell)), 1, -1)
        traversible |= around.astype(bool) & ~obstacles
        traversible |= maps.visited[window]  # where the agent's centre has been, it can be again
        traversible[local_agent] = True
        return traversible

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

    def frontier_mask(self, window=None, min_cells: int | None = None) -> np.ndarray:
        """Explored free cells 4-adjacent to unexplored cells, in clusters of useful size (at least
        ``min_cells``, default ``min_frontier_cells``)."""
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
        keep[1:] = stats[1:, cv2.CC_STAT_AREA] >= (min_cells or self.params.min_frontier_cells)
        return keep[labels]

    def _choose_goal(self, traversible, local_agent, window, offset, min_cells: int | None = None) -> tuple[int, int] | None:
        maps = self.maps
        frontier = self.frontier_mask(window, min_cells)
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
        if self._looping(position):
            return True
        if self._progress_anchor is None or np.linalg.norm(position - self._progress_anchor[0]) > 0.1:
            self._progress_anchor = (np.array(position), self._steps)
            return False
        return self._steps - self._progress_anchor[1] > self.params.stuck_steps

    def _looping(self, position: np.ndarray) -> bool:
        """Every position of the last ``LOOP_STEPS`` steps (since the last abandon) within ``LOOP_RADIUS``."""
        if len(self.trajectory) - self._loop_from < LOOP_STEPS:
            return False
        recent = np.asarray(self.trajectory[-LOOP_STEPS:])  # [LOOP_STEPS, 3]
        return bool(np.linalg.norm(recent - position, axis=1).max() < LOOP_RADIUS)

    def _start_escape(self) -> bool:
        """Set the escape (``params.escape``); False when there is nowhere to back out to."""
        return self._start_retrace() if self.params.escape == "retrace" else self._start_backtrack()

    def _escape_step(self, yaw: float, window, offset: tuple[int, int], agent_cell: tuple[int, int],
                     local_agent: tuple[int, int]) -> str | None:
        """The next escape action; None once the escape is over (it is then cleared)."""
        if self.params.escape == "retrace":
            return self._retrace_step(yaw, agent_cell)
        return self._backtrack_step(yaw, window, offset, agent_cell, local_agent)

    def _start_backtrack(self) -> bool:
        """``escape: backtrack``: the escape target is the point ``ESCAPE_BACK`` metres of travelled
        path back along the agent's path (at least 0.2 m from it), reached by planning on the map."""
        if len(self.trajectory) < 2:
            return False
        here = self.trajectory[-1]
        travelled = 0.0
        for previous, point in zip(reversed(self.trajectory[:-1]), reversed(self.trajectory[1:])):
            travelled += float(np.linalg.norm(point - previous))
            if travelled >= ESCAPE_BACK and np.linalg.norm(previous - here) > 0.2:
                row, col = self.maps.frame.world_to_cell(previous[0], previous[2])
                self._escape = ((int(row), int(col)), ESCAPE_STEPS)
                return True
        return False

    def _backtrack_step(self, yaw: float, window, offset: tuple[int, int], agent_cell: tuple[int, int],
                        local_agent: tuple[int, int]) -> str | None:
        """The next action backing out towards the escape target; None once there, out of steps or blocked."""
        target, left = self._escape
        local_target = (target[0] - offset[0], target[1] - offset[1])
        p = self.params
        near = math.hypot(local_target[0] - local_agent[0], local_target[1] - local_agent[1]) * self.maps.params.cell
        inside = 0 <= local_target[0] < window[0].stop - window[0].start and 0 <= local_target[1] < window[1].stop - window[1].start
        if left <= 0 or near < 0.15 or not inside:
            self._escape = None
            return None
        traversible = self._traversible(window, local_agent, p.agent_radius)
        goal_mask = np.zeros(traversible.shape, bool)
        goal_mask[local_target] = True
        traversible[local_target] = True
        waypoint = select_waypoint(distance_field(traversible, goal_mask, self.maps.params.cell), traversible,
                                   local_agent, p.waypoint_cells)
        if waypoint is None:
            self._escape = None
            return None
        self._escape = (target, left - 1)
        self._progress_anchor = None  # the escape is progress of its own
        return self._towards(yaw, agent_cell, local_agent, waypoint)

    def _start_retrace(self) -> bool:
        """``escape: retrace``: the escape route is the agent's own path retraced, latest position
        first, back to the latest position at least ``ESCAPE_BACK`` metres (straight-line) from
        where it stands (else the farthest one), loops cut out. A spot the agent got into it can
        leave the way it came, which a plan on its map may not find (the cells it squeezed through
        are narrower than its dilated obstacles, and a path that went back and forth has travelled
        far without getting away)."""
        if len(self.trajectory) < 2:
            return False
        here = self.trajectory[-1]
        path = np.asarray(self.trajectory[:-1])  # [T, 3]
        away = np.linalg.norm(path - here, axis=1)  # [T]
        far_enough = np.nonzero(away >= ESCAPE_BACK)[0]
        first = int(far_enough[-1]) if len(far_enough) else int(np.argmax(away))
        if away[first] <= ROUTE_SAME:
            return False
        route: list[np.ndarray] = []
        for point in path[first:][::-1]:
            if np.linalg.norm(point - here) < ROUTE_SAME:
                route.clear()  # back where it stands: what came before is a loop
                continue
            same = [k for k, q in enumerate(route) if np.linalg.norm(point - q) < ROUTE_SAME]
            if same:
                del route[same[0] + 1:]  # a loop back to an earlier route point: cut it out
                continue
            route.append(point)
        if not route:
            return False
        self._escape = (route, ESCAPE_STEPS)
        return True

    def _retrace_step(self, yaw: float, agent_cell: tuple[int, int]) -> str | None:
        """The next action along the escape route (towards its next point; a heading that bumped
        without moving at this cell is replaced by the nearest other one); None once it is done or
        out of steps."""
        route, left = self._escape
        here = self.trajectory[-1]
        while route and np.linalg.norm(route[0] - here) < ROUTE_REACHED:
            route.pop(0)
        if left <= 0 or not route:
            self._escape = None
            return None
        row, col = self.maps.frame.world_to_cell(route[0][0], route[0][2])
        self._escape = (route, left - 1)
        self._progress_anchor = None  # the escape is progress of its own
        return self._towards(yaw, agent_cell, agent_cell, (int(row), int(col)))  # a bumped heading is not retried

    def _towards(self, yaw: float, agent_cell: tuple[int, int], local_agent: tuple[int, int], waypoint: tuple[int, int]) -> str:
        """:func:`action_towards`, except that a heading which bumped without moving at this cell
        is not taken again: the nearest other heading within 90 degrees of the waypoint's is."""
        blocked = self._blocked.get(agent_cell)
        action = action_towards(yaw, local_agent, waypoint, self.params.turn_angle)
        if not blocked:
            return action
        error = heading_error(yaw, local_agent, waypoint)
        turn = math.radians(self.params.turn_angle)
        options = []
        for k in range(-int(math.pi / turn), int(math.pi / turn) + 1):
            deviation = abs(math.remainder(error - k * turn, 2 * math.pi))
            if _yaw_key(yaw + k * turn) not in blocked and deviation <= math.pi / 2:
                options.append((deviation, abs(k), k))
        if not options:
            return action
        k = min(options)[2]
        return Action.MOVE_FORWARD.label if k == 0 else (Action.TURN_LEFT.label if k > 0 else Action.TURN_RIGHT.label)

    def _abandon(self, local_goal: tuple[int, int], offset: tuple[int, int]) -> None:
        maps = self.maps
        g = (local_goal[0] + offset[0], local_goal[1] + offset[1])
        radius = int(round(self.params.blacklist_radius / maps.params.cell))
        cv2.circle(self.blacklist.view(np.uint8), (g[1], g[0]), radius, 1, -1)
        self.goal_cell = None
        self._progress_anchor = None
        self._loop_from = len(self.trajectory)
        self.goals_abandoned += 1
