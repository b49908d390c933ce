"""Exploration coverage over many world seeds: world + frontier exploration only (no episodes, no map).

    python bench/sweep_coverage.py [--seeds 0-11] [--rooms 5 8] [--area 110 190] [--navigable 50 200]
        [--out DIR] [--csv FILE] [--escape backtrack|retrace] [config args]

For each seed: draws a scene as the world stage does (``steps.world.__main__.build_scene``: six
goal categories, navigable area within ``--navigable``; the floor from ``--rooms`` / ``--area``,
other world settings from the config), writes its files under ``--out`` (a temporary folder by
default), starts the frontier explorer at a seeded random navigable pose (the episodes' starts are
such points) and measures, as the ``explore_coverage`` rule does, the share of the navigable floor
inside some kept frame's view (``steps.evaluation.coverage``). Also per scene: why exploration
ended, steps, the rooms the agent never entered and the least-seen room (with its kind), and
the seconds the world and the exploration took. Prints one line per seed and a Markdown table;
``--csv`` writes the table too. A benchmark, not a test: it fails nothing.
"""

from __future__ import annotations

import argparse
import copy
import csv
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from steps.cli import add_config_arguments, resolve_config
from steps.datasets.iin import Episode
from steps.evaluation.coverage import occluders_at_height, seen_cells
from steps.explore.run import explore, explorer_params
from steps.geometry import quat_from_yaw
from steps.sim.factory import open_simulator
from steps.sim.params import simulator_params
from steps.world.__main__ import build_scene
from steps.world.files import ScenePaths, load_mesh_objects, write_scene


class PoseRecorder:
    """Stands in for the observation writer: keeps only the kept frames' camera poses."""

    def __init__(self) -> None:
        self.c2w: list[np.ndarray] = []

    def append(self, frame) -> None:
        self.c2w.append(np.array(frame.c2w))


def parse_seeds(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        low, _, high = part.partition("-")
        out += list(range(int(low), int(high or low) + 1))
    return out


def room_cells(grid, room) -> tuple[slice, slice]:
    r0, c0 = grid.world_to_cell(room["x0"], room["z0"])
    r1, c1 = grid.world_to_cell(room["x1"], room["z1"])
    return slice(max(r0, 0), r1 + 1), slice(max(c0, 0), c1 + 1)


def sweep_one(config: dict, seed_index: int, out_dir: Path) -> dict:
    name = f"sweep{seed_index:03d}"
    start = time.perf_counter()
    scene, grid, seed = build_scene(config, "sweep", name, seed_index)
    paths = ScenePaths(out_dir / name, name)
    write_scene(paths, scene, grid, seed)
    world_seconds = time.perf_counter() - start
    rng = np.random.default_rng(seed)
    points = grid.navigable_points()
    position = points[int(rng.integers(len(points)))]
    episode = Episode("0", f"sweep/{name}/{name}.glb", "", [float(v) for v in position],
                      [float(v) for v in quat_from_yaw(rng.uniform(-math.pi, math.pi))], 0.0, 0.0, "chair", "0", 0)
    sim_params = simulator_params(config)
    params, keep = explorer_params(config)
    sim = open_simulator(sim_params, episode, paths.directory)
    recorder = PoseRecorder()
    result = explore(sim, episode, params, keep, recorder, progress=False)
    sim.close()
    c2w = np.array(recorder.c2w).reshape(-1, 4, 4)
    primitives = [p for o in load_mesh_objects(paths.glb) for p in o.primitives]
    height = float(np.median(c2w[:, 1, 3])) if len(c2w) else grid.floor_height
    sensor = config["simulator"]["sensor"]
    seen = seen_cells(grid, c2w, sensor["hfov"], sensor["max_depth"], occluders_at_height(grid, primitives, height))
    coverage = float((seen & grid.navigable).sum() / max(1, grid.navigable.sum()))
    visited = np.zeros(grid.shape, bool)
    for p in result.trajectory:
        row, col = grid.world_to_cell(p[0], p[2])
        if grid.in_bounds(row, col):
            visited[row, col] = True
    unentered, least = [], (2.0, "")
    rooms = [{"index": r.index, "kind": r.kind, "x0": r.x0, "z0": r.z0, "x1": r.x1, "z1": r.z1} for r in scene.plan.rooms]
    for room in rooms:
        rows, cols = room_cells(grid, room)
        navigable = grid.navigable[rows, cols]
        if not navigable.any():
            continue
        share = float((seen[rows, cols] & navigable).sum() / navigable.sum())
        if share < least[0]:
            least = (share, f"{room['kind']} {room['index']}")
        if not visited[rows, cols].any():
            unentered.append(f"{room['kind']} {room['index']}")
    return {
        "seed": seed_index, "scene": name, "rooms": len(rooms), "floor_m2": round(scene.plan.area, 1),
        "navigable_m2": round(grid.navigable_area, 1), "objects": len(scene.objects),
        "coverage": round(coverage, 4), "finished": result.finished_reason, "steps": result.steps,
        "frames": len(c2w), "unentered_rooms": "; ".join(unentered) or "-",
        "least_seen_room": f"{least[1]} ({least[0]:.2f})", "world_s": round(world_seconds, 1),
        "explore_s": round(result.seconds, 1),
    }


def markdown(rows: list[dict]) -> str:
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(str(r[k]) for k in keys) + " |" for r in rows]
    cov = np.array([r["coverage"] for r in rows])
    lines.append("")
    lines.append(f"coverage: min {cov.min():.4f}, median {np.median(cov):.4f}, mean {cov.mean():.4f}; "
                 f"{int((cov >= 0.95).sum())} of {len(cov)} scenes >= 0.95")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", default="0-11", help="scene indices of the sweep split, e.g. 0-11 or 0,3,5-7")
    parser.add_argument("--rooms", type=int, nargs=2, default=(5, 8))
    parser.add_argument("--area", type=float, nargs=2, default=(110.0, 190.0), help="floor area drawn, m^2")
    parser.add_argument("--navigable", type=float, nargs=2, default=(50.0, 200.0), help="accepted navigable area, m^2")
    parser.add_argument("--out", type=Path, help="where the scenes are written (default: a temporary folder)")
    parser.add_argument("--csv", type=Path)
    parser.add_argument("--escape", choices=("backtrack", "retrace"),
                        help="how a stuck explorer backs out (default: the config's explore.escape)")
    add_config_arguments(parser)
    args = parser.parse_args(argv)
    config = copy.deepcopy(resolve_config(args))
    if args.escape is not None:
        config["explore"]["escape"] = args.escape
    scene = config["world"]["scene"]
    scene["rooms"], scene["area_m2"], scene["navigable_m2"] = list(args.rooms), list(args.area), list(args.navigable)
    config["world"]["splits"]["sweep"] = {"scenes": max(parse_seeds(args.seeds)) + 1, "episodes_per_scene": 1}
    rows = []
    with tempfile.TemporaryDirectory(prefix="sweep_coverage_") as tmp:
        out_dir = args.out or Path(tmp)
        for index in parse_seeds(args.seeds):
            row = sweep_one(config, index, out_dir)
            rows.append(row)
            print(row, flush=True)
    table = markdown(rows)
    print(table)
    if args.csv is not None:
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        with open(args.csv, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
