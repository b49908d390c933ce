"""The agent's own top-down maps, built from its depth images and camera poses only.

The map frame is world-aligned with square cells of ``cell`` metres: cell ``[row, col]`` has its
centre at world ``x = origin_x + col * cell``, ``z = origin_z + row * cell``. The map is allocated
around the agent's start (``size_m`` on a side), so it needs no knowledge of the scene.

- *obstacle map*: cells holding depth points within ``obstacle_band`` metres above the floor,
  plus cells marked blocked after a failed forward step.
- *exploration map*: cells the camera's frustum has seen: the cells that the floor projection of
  every level or downward depth ray crosses, up to its hit or ``max_depth``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..geometry import intrinsics


@dataclass(frozen=True)
class OccupancyParams:
    cell: float  # metres
    size_m: float  # metres, side of the square map around the start
    obstacle_band: tuple[float, float]  # metres above the floor
    pixel_stride: int  # use every k-th pixel row and column of the depth image
    min_depth: float  # metres; readings at or below are "too close to tell"
    max_depth: float  # metres; readings at or above are "nothing within range"


@dataclass
class MapFrame:
    origin_x: float  # metres, world x of column 0's centre
    origin_z: float  # metres, world z of row 0's centre
    cell: float  # metres
    shape: tuple[int, int]

    def world_to_cell(self, x: float | np.ndarray, z: float | np.ndarray):
        return np.rint((np.asarray(z) - self.origin_z) / self.cell).astype(int), np.rint((np.asarray(x) - self.origin_x) / self.cell).astype(int)

    def cell_to_world(self, row, col):
        return self.origin_x + np.asarray(col) * self.cell, self.origin_z + np.asarray(row) * self.cell

    def in_bounds(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        return (rows >= 0) & (rows < self.shape[0]) & (cols >= 0) & (cols < self.shape[1])


def back_project(depth: np.ndarray, c2w: np.ndarray, hfov: float, stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """World points [N, 3] of the sampled pixels and their (row, col) [N, 2] in the image.

    ``depth`` is planar camera z [H, W]; ``c2w`` a habitat camera-to-world [4, 4].
    """
    height, width = depth.shape
    k = intrinsics(width, height, hfov)
    v, u = np.mgrid[stride // 2 : height : stride, stride // 2 : width : stride]
    z = depth[v, u].astype(np.float64)
    x = (u + 0.5 - k[0, 2]) / k[0, 0] * z
    y = -(v + 0.5 - k[1, 2]) / k[1, 1] * z
    cam = np.stack([x, y, -z], axis=-1).reshape(-1, 3)  # habitat camera looks along -z
    world = cam @ c2w[:3, :3].T + c2w[:3, 3]
    return world, np.stack([v.ravel(), u.ravel()], axis=1)


class ExplorationMaps:
    """Obstacle and exploration maps updated from one observation at a time."""

    def __init__(self, params: OccupancyParams, start: np.ndarray, floor_height: float):
        self.params = params
        n = int(math.ceil(params.size_m / params.cell)) | 1
        half = (n // 2) * params.cell
        self.frame = MapFrame(float(start[0]) - half, float(start[2]) - half, params.cell, (n, n))
        self.floor_height = float(floor_height)
        self.obstacles = np.zeros((n, n), bool)  # [R, C]
        self.explored = np.zeros((n, n), bool)  # [R, C]
        self.visited = np.zeros((n, n), bool)  # [R, C], cells the agent's centre passed
        self._last_visited: tuple[int, int] | None = None
        self.last_view_cells: tuple[np.ndarray, np.ndarray] | None = None  # (rows, cols) the latest update carved

    def _sampled(self, depth: np.ndarray, c2w: np.ndarray, hfov: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World points [N, 3] of the sampled pixels, their depth readings [N] and the valid mask [N]."""
        p = self.params
        points, _ = back_project(depth, c2w, hfov, p.pixel_stride)
        d = depth[p.pixel_stride // 2 :: p.pixel_stride, p.pixel_stride // 2 :: p.pixel_stride].ravel()
        return points, d, d > p.min_depth + 1e-4

    def carved_cells(self, depth: np.ndarray, c2w: np.ndarray, hfov: float,
                     sampled: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(rows, cols) of the map cells one depth image [H, W] sees: the floor projection of every
        valid ray that looks level or down, to its hit or to max range (a ray looking up passes over
        things that hide the floor). In bounds; a cell may repeat."""
        points, _, valid = sampled if sampled is not None else self._sampled(depth, c2w, hfov)
        eye = c2w[:3, 3]
        targets = points[valid & (points[:, 1] <= eye[1] + 1e-6)]
        offsets = targets[:, [0, 2]] - eye[[0, 2]]
        lengths = np.linalg.norm(offsets, axis=1)
        steps = int(math.ceil(lengths.max() / (0.5 * self.params.cell))) + 1 if len(lengths) else 0
        if not steps:
            return np.zeros(0, int), np.zeros(0, int)
        t = np.linspace(0.0, 1.0, steps)
        xs = eye[0] + offsets[:, 0:1] * t
        zs = eye[2] + offsets[:, 1:2] * t
        rows, cols = self.frame.world_to_cell(xs.ravel(), zs.ravel())
        ok = self.frame.in_bounds(rows, cols)
        return rows[ok], cols[ok]

    def update(self, depth: np.ndarray, c2w: np.ndarray, hfov: float) -> None:
        """Add one depth image [H, W] (metres, planar) taken from ``c2w``."""
        p = self.params
        points, d, valid = sampled = self._sampled(depth, c2w, hfov)
        hit = valid & (d < p.max_depth - 1e-4)
        rows, cols = self.last_view_cells = self.carved_cells(depth, c2w, hfov, sampled)
        self.explored[rows, cols] = True
        # Obstacles: hits within the height band.
        heights = points[:, 1] - self.floor_height
        band = hit & (heights >= p.obstacle_band[0]) & (heights <= p.obstacle_band[1])
        rows, cols = self.frame.world_to_cell(points[band, 0], points[band, 2])
        ok = self.frame.in_bounds(rows, cols)
        self.obstacles[rows[ok], cols[ok]] = True

    def mark_visited(self, position: np.ndarray) -> None:
        """The agent's centre is at ``position``: its cell, and the straight segment from the last
        visited cell (the agent moved along it), become visited and explored."""
        row, col = self.frame.world_to_cell(position[0], position[2])
        if self.frame.in_bounds(row, col):
            last = self._last_visited or (int(row), int(col))
            for grid in (self.visited, self.explored):  # 4-connected, as the planner moves
                cv2.line(grid.view(np.uint8), (last[1], last[0]), (int(col), int(row)), 1, 1, cv2.LINE_4)
            self._last_visited = (int(row), int(col))

    def mark_blocked_ahead(self, position: np.ndarray, yaw: float, near: float, far: float, half_width: float) -> None:
        """After a blocked forward step: the cells ``near``-``far`` metres ahead become obstacles."""
        forward = np.array([-math.sin(yaw), -math.cos(yaw)])  # (x, z)
        left = np.array([-forward[1], forward[0]])
        for along in np.arange(near, far + 1e-9, self.params.cell / 2):
            for across in np.arange(-half_width, half_width + 1e-9, self.params.cell / 2):
                x, z = np.array([position[0], position[2]]) + along * forward + across * left
                row, col = self.frame.world_to_cell(x, z)
                if self.frame.in_bounds(row, col):
                    self.obstacles[row, col] = True
