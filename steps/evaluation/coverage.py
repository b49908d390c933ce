"""Evaluation only: ground-truth coverage of an exploration run (never read by the agent or the method).

    python -m steps.evaluation.coverage --observations results/val/<SceneID>/observations.h5 \
        --glb <scene dir>/<SceneID>.glb --navgrid <scene dir>/<SceneID>.navgrid.npz \
        --out results/val/<SceneID>/exploration_coverage.json [config args]


A navigable cell of the simulator's navigation grid counts as *seen* when it lies inside the
horizontal field of view of some kept frame, within the sensor's maximum (planar) depth, with a clear line
of sight at the camera's height: the occluders are the scene's true geometry cut by the horizontal
plane through the camera (walls, doors' frames, tall furniture; low furniture does not hide what
is behind it from a camera above it).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from .. import config as cfg
from ..atomic import write_json
from ..cli import add_config_arguments, resolve_config, setup_logging
from ..explore.store import ObservationFileError, ObservationReader
from ..world.files import load_mesh_objects
from ..world.mesh import Primitive
from ..world.navgrid import NavGrid, fill_triangles


def occluders_at_height(grid: NavGrid, primitives: list[Primitive], height: float) -> np.ndarray:
    """bool [R, C]: cells holding geometry that crosses the horizontal plane ``y = height``."""
    mask = np.zeros(grid.shape, np.uint8)
    tris = []
    for p in primitives:
        t = p.positions[p.indices.astype(np.int64)]  # [F, 3, 3]
        t = t[(t[..., 1].min(axis=1) <= height) & (t[..., 1].max(axis=1) >= height)]
        if len(t):
            tris.append(np.stack([(t[..., 0] - grid.origin_x) / grid.cell, (t[..., 2] - grid.origin_z) / grid.cell], axis=-1))
    if tris:
        fill_triangles(mask, np.concatenate(tris))
    return mask.astype(bool)


def seen_cells(grid: NavGrid, c2w: np.ndarray, hfov_deg: float, max_depth: float, blocked: np.ndarray,
               rays_per_degree: float = 2.0) -> np.ndarray:
    """bool [R, C]: cells within the frustums of the cameras ``c2w`` [N, 4, 4], occluded by ``blocked``."""
    seen = np.zeros(grid.shape, bool)
    n_rays = max(2, int(math.ceil(hfov_deg * rays_per_degree)))
    n_samples = int(math.ceil(max_depth / (0.5 * grid.cell))) + 1
    distances = np.linspace(0.0, max_depth, n_samples)  # [S]
    for pose in np.asarray(c2w):
        forward = -pose[:3, 2]
        yaw = math.atan2(-forward[0], -forward[2])
        offsets = np.radians(np.linspace(-hfov_deg / 2, hfov_deg / 2, n_rays))  # [A]
        angles = yaw + offsets
        # Depth is planar: a ray off the optical axis reaches max_depth / cos(offset).
        reach = distances[None, :] / np.cos(offsets)[:, None]  # [A, S]
        xs = pose[0, 3] - np.sin(angles)[:, None] * reach
        zs = pose[2, 3] - np.cos(angles)[:, None] * reach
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


def navigable_coverage(grid: NavGrid, primitives: list[Primitive], c2w: np.ndarray, hfov_deg: float, max_depth: float) -> float:
    """Fraction of the navigable area seen by the frames ``c2w`` [N, 4, 4] of a scene's ``primitives``."""
    camera_height = float(np.median(np.asarray(c2w)[:, 1, 3])) if len(c2w) else grid.floor_height
    seen = seen_cells(grid, c2w, hfov_deg, max_depth, occluders_at_height(grid, primitives, camera_height))
    return float((seen & grid.navigable).sum() / max(1, grid.navigable.sum()))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m steps.evaluation.coverage", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--observations", type=Path, required=True)
    parser.add_argument("--glb", type=Path, required=True, help="the scene's mesh (true geometry)")
    parser.add_argument("--navgrid", type=Path, required=True, help="the scene's navigation grid")
    parser.add_argument("--out", type=Path, required=True, help="JSON: coverage_navigable, navigable_m2, frames")
    add_config_arguments(parser)
    args = parser.parse_args(argv)
    log = setup_logging(args.log)
    try:
        sensor = resolve_config(args)["simulator"]["sensor"]
        with ObservationReader(args.observations) as reader:
            poses = reader.c2w
        grid = NavGrid.load(args.navgrid)
        primitives = [p for o in load_mesh_objects(args.glb) for p in o.primitives]
        result = {
            "coverage_navigable": round(navigable_coverage(grid, primitives, poses, sensor["hfov"], sensor["max_depth"]), 4),
            "navigable_m2": round(grid.navigable_area, 2),
            "frames": int(len(poses)),
        }
        write_json(args.out, result)
        log.info("%s: %s", args.observations, result)
    except (cfg.ConfigError, ObservationFileError, ValueError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
