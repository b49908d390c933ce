"""Ground-truth coverage of an exploration run, measured by the harness (never by the agent).

A navigable cell of the simulator's navigation grid counts as *seen* when it lies inside the
horizontal field of view of some kept frame, within the sensor's maximum depth, with a clear line
of sight over the ground-truth obstacle footprint (walls and furniture up to the agent's height).
"""

from __future__ import annotations

import math

import numpy as np

from ..world.navgrid import NavGrid


def seen_cells(grid: NavGrid, c2w: np.ndarray, hfov_deg: float, max_depth: float, rays_per_degree: float = 2.0) -> np.ndarray:
    """bool [R, C]: cells within the frustums of the cameras ``c2w`` [N, 4, 4], occluded by obstacles."""
    seen = np.zeros(grid.shape, bool)
    blocked = grid.obstacles if grid.obstacles is not None else ~grid.navigable
    n_rays = max(2, int(math.ceil(hfov_deg * rays_per_degree)))
    n_samples = int(math.ceil(max_depth / (0.5 * grid.cell))) + 1
    distances = np.linspace(0.0, max_depth, n_samples)  # [S]
    for pose in np.asarray(c2w):
        forward = -pose[:3, 2]
        yaw = math.atan2(-forward[0], -forward[2])
        angles = yaw + np.radians(np.linspace(-hfov_deg / 2, hfov_deg / 2, n_rays))  # [A]
        xs = pose[0, 3] - np.sin(angles)[:, None] * distances  # [A, S]
        zs = pose[2, 3] - np.cos(angles)[:, None] * distances
        rows = np.rint((zs - grid.origin_z) / grid.cell).astype(int)
        cols = np.rint((xs - grid.origin_x) / grid.cell).astype(int)
        inside = (rows >= 0) & (rows < grid.shape[0]) & (cols >= 0) & (cols < grid.shape[1])
        hit = np.zeros_like(inside)
        hit[inside] = blocked[rows[inside], cols[inside]]
        hit |= ~inside
        # Each ray sees its samples up to (and including) its first blocked one.
        first = np.where(hit.any(axis=1), hit.argmax(axis=1), n_samples)
        visible = np.arange(n_samples)[None, :] <= first[:, None]
        ok = visible & inside
        seen[rows[ok], cols[ok]] = True
    return seen


def coverage(grid: NavGrid, c2w: np.ndarray, hfov_deg: float, max_depth: float) -> float:
    """Fraction of the navigable area seen by the frames ``c2w`` [N, 4, 4]."""
    seen = seen_cells(grid, c2w, hfov_deg, max_depth)
    return float((seen & grid.navigable).sum() / max(1, grid.navigable.sum()))
