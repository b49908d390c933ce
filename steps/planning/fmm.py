"""Planner pieces shared by frontier exploration and Gaussian navigation.

All maps are top-down boolean grids ``[R, C]`` (row = z, column = x, square cells of ``cell``
metres) in the agent's own map frame (:class:`steps.planning.grid.MapFrame`).

- :func:`distance_field`: geodesic metres to a goal set over traversible cells (Fast Marching).
- :func:`select_waypoint`: the short-term goal: the lowest-distance cell on a ring of
  ``step_cells`` around the agent that is reachable in a straight line (a local minimum of the
  field within the agent's reach, as the paper describes).
- :func:`action_towards`: turn towards the waypoint until the heading error is within half a
  turn, then move forward.
"""

from __future__ import annotations

import math

import cv2
import numpy as np


def dilate(mask: np.ndarray, radius_cells: float) -> np.ndarray:
    """Binary dilation of ``mask`` [R, C] by a disk of ``radius_cells``."""
    if radius_cells <= 0:
        return mask.copy()
    k = int(math.ceil(radius_cells))
    yy, xx = np.mgrid[-k : k + 1, -k : k + 1]
    disk = ((yy**2 + xx**2) <= radius_cells**2 + 1e-9).astype(np.uint8)
    return cv2.dilate(mask.astype(np.uint8), disk).astype(bool)


def distance_field(traversible: np.ndarray, goal: np.ndarray, cell: float) -> np.ndarray:
    """Geodesic metres [R, C] from every traversible cell to the nearest goal cell; inf elsewhere.

    ``traversible`` and ``goal`` are bool [R, C]; goal cells count as traversible.
    """
    import skfmm

    passable = traversible | goal
    field = np.full(goal.shape, np.inf)
    if not goal.any():
        return field
    phi = np.ma.MaskedArray(np.where(goal, -1.0, 1.0), mask=~passable)
    try:
        dist = skfmm.distance(phi, dx=cell)
    except ValueError:  # no zero level set: the goal touches no passable cell (or fills them all)
        field[goal] = 0.0
        return field
    values = np.asarray(dist.filled(np.inf), np.float64) + cell / 2
    values[goal] = 0.0
    values[np.ma.getmaskarray(dist) & ~goal] = np.inf
    values[~passable] = np.inf
    return values


def _line_clear(traversible: np.ndarray, start: tuple[int, int], end: tuple[int, int]) -> bool:
    n = max(abs(end[0] - start[0]), abs(end[1] - start[1])) + 1
    rows = np.rint(np.linspace(start[0], end[0], n)).astype(int)
    cols = np.rint(np.linspace(start[1], end[1], n)).astype(int)
    return bool(traversible[rows, cols].all())


def select_waypoint(field: np.ndarray, traversible: np.ndarray, agent_cell: tuple[int, int], step_cells: int) -> tuple[int, int] | None:
    """The reachable cell within ``step_cells`` of the agent with the lowest distance; None if stuck."""
    r0, c0 = agent_cell
    rows, cols = field.shape
    best, best_value = None, field[r0, c0] if 0 <= r0 < rows and 0 <= c0 < cols else np.inf
    for radius in range(step_cells, 0, -1):
        for k in range(8 * radius):
            angle = 2 * math.pi * k / (8 * radius)
            r = int(round(r0 + radius * math.sin(angle)))
            c = int(round(c0 + radius * math.cos(angle)))
            if not (0 <= r < rows and 0 <= c < cols) or not np.isfinite(field[r, c]):
                continue
            if field[r, c] < best_value - 1e-9 and _line_clear(traversible | (field == 0), (r0, c0), (r, c)):
                best, best_value = (r, c), field[r, c]
        if best is not None:
            return best
    return best


def heading_error(agent_yaw: float, agent_cell: tuple[int, int], target_cell: tuple[int, int]) -> float:
    """Signed radians to turn left (+) from ``agent_yaw`` to face ``target_cell``.

    Map frame: columns grow with world x, rows with world z; yaw 0 looks along -z.
    """
    dz = target_cell[0] - agent_cell[0]
    dx = target_cell[1] - agent_cell[1]
    target_yaw = math.atan2(-dx, -dz)
    return math.remainder(target_yaw - agent_yaw, 2 * math.pi)


def action_towards(agent_yaw: float, agent_cell: tuple[int, int], target_cell: tuple[int, int], turn_angle_deg: float) -> str:
    """``"turn_left"``, ``"turn_right"`` or ``"move_forward"`` to head for ``target_cell``."""
    error = heading_error(agent_yaw, agent_cell, target_cell)
    half_turn = math.radians(turn_angle_deg) / 2
    if error > half_turn:
        return "turn_left"
    if error < -half_turn:
        return "turn_right"
    return "move_forward"
