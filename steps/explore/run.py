"""One scene's exploration episode: drive the frontier explorer and record the frames it keeps."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from ..datasets.iin import Episode
from ..geometry import intrinsics
from ..sim.interface import Action, Observation, Simulator
from ..params import build
from .frontier import ExplorerParams, FrontierExplorer
from .store import Frame, ObservationWriter


@dataclass(frozen=True)
class KeepParams:
    mode: str  # "every" | "every_k" | "pose_change"
    every_k: int  # steps, with mode every_k
    min_translation: float  # metres since the last kept frame, with mode pose_change
    min_rotation: float  # degrees since the last kept frame, with mode pose_change
    min_new_area: float = 0.0  # m^2; with mode pose_change a frame that sees this much floor no kept frame saw is kept too (0 = off)

    def __post_init__(self) -> None:
        if self.mode not in ("every", "every_k", "pose_change"):
            raise ValueError(f"explore.keep.mode must be every, every_k or pose_change, got {self.mode!r}")


class FrameSelector:
    """Decides which observations go to the store.

    With ``min_new_area`` the selector also keeps a frame whose view (``view_cells``: the map cells
    its depth sees, :meth:`ExplorationMaps.carved_cells`; the explorer's map update has carved them
    already, ``ExplorationMaps.last_view_cells``) holds at least that much floor that no kept
    frame has seen: turning in place by less than ``min_rotation`` with a camera narrower than the
    turn leaves wedges of floor that only the dropped frames saw, and the map never learns them.
    """

    def __init__(self, params: KeepParams, map_shape: tuple[int, int] | None = None, cell: float = 0.0):
        self.params = params
        self._last: np.ndarray | None = None
        self._cell_area = cell * cell
        self._seen = np.zeros(map_shape, bool) if map_shape is not None and params.min_new_area > 0 else None  # [R, C]

    def keep(self, step: int, c2w: np.ndarray, view_cells: tuple[np.ndarray, np.ndarray] | None = None) -> bool:
        """``view_cells``: the frame's seen map cells (rows, cols), None without depth."""
        p = self.params
        if self._last is None or p.mode == "every":
            decision = True
        elif p.mode == "every_k":
            decision = step % p.every_k == 0
        else:
            moved = float(np.linalg.norm(c2w[:3, 3] - self._last[:3, 3]))
            cos = (np.trace(self._last[:3, :3].T @ c2w[:3, :3]) - 1.0) / 2.0
            turned = math.degrees(math.acos(max(-1.0, min(1.0, cos))))
            decision = moved >= p.min_translation or turned >= p.min_rotation
            if not decision and self._seen is not None and view_cells is not None:
                rows, cols = view_cells
                new = ~self._seen[rows, cols]
                unique = np.unique(rows[new] * self._seen.shape[1] + cols[new]).size
                decision = unique * self._cell_area >= p.min_new_area
        if decision:
            self._last = np.array(c2w)
            if self._seen is not None and view_cells is not None:
                self._seen[view_cells] = True
        return decision


@dataclass
class ExploreResult:
    steps: int
    frames_kept: int
    collisions: int
    goals_abandoned: int
    finished_reason: str
    seconds: float
    trajectory: np.ndarray  # [T, 3] agent floor positions per step
    explorer: FrontierExplorer = field(repr=False)

    def stats(self) -> dict:
        maps = self.explorer.maps
        return {
            "steps": self.steps,
            "frames_kept": self.frames_kept,
            "collisions": self.collisions,
            "goals_abandoned": self.goals_abandoned,
            "finished_reason": self.finished_reason,
            "seconds": round(self.seconds, 2),
            "agent_explored_m2": round(float(maps.explored.sum()) * maps.params.cell**2, 2),
            "path_length_m": round(float(np.linalg.norm(np.diff(self.trajectory, axis=0), axis=1).sum()), 2) if len(self.trajectory) > 1 else 0.0,
        }


def explorer_params(config: dict) -> tuple[ExplorerParams, KeepParams]:
    """Typed parameters from the validated ``explore``, ``simulator`` and ``agent`` sections."""
    e, s = config["explore"], config["simulator"]
    occupancy = {"cell": e["map_cell"], "size_m": e["map_size"], "obstacle_band": e["obstacle_band"],
                 "pixel_stride": e["pixel_stride"], "min_depth": s["sensor"]["min_depth"], "max_depth": s["sensor"]["max_depth"]}
    own = ("max_steps", "obstacle_margin", "min_frontier_cells", "goal_reached", "waypoint_cells", "stuck_steps",
           "blacklist_radius", "initial_spin", "escape")
    explorer = build(ExplorerParams, {"occupancy": occupancy, "agent_radius": config["agent"]["radius"],
                                      "turn_angle": s["turn_angle"], "hfov": s["sensor"]["hfov"],
                                      **{k: e[k] for k in own}}, "explore")
    return explorer, build(KeepParams, e["keep"], "explore.keep")


def _frame(obs: Observation) -> Frame:
    return Frame(obs.rgb, obs.depth, obs.semantic, obs.camera_pose, obs.step)


def explore(sim: Simulator, start: Episode, params: ExplorerParams, keep: KeepParams, writer: ObservationWriter | None,
            progress: bool = True) -> ExploreResult:
    """Explore ``sim``'s scene from ``start``'s start pose; append kept frames to ``writer``."""
    began = time.perf_counter()
    explorer = FrontierExplorer(params)
    obs = sim.reset(start)
    explorer.reset(start, obs)
    maps = explorer.maps
    selector = FrameSelector(keep, maps.frame.shape, maps.params.cell)
    kept = 0
    with tqdm(total=params.max_steps, desc="explore", unit="step", disable=not progress, leave=False) as bar:
        while True:
            action = explorer.act(obs)  # updates the maps with obs (carving its view once)
            view_cells = None if obs.depth is None else maps.last_view_cells
            if selector.keep(obs.step, obs.camera_pose, view_cells):
                if writer is not None:
                    writer.append(_frame(obs))
                kept += 1
            if action == Action.STOP.label:
                break
            obs = sim.step(action)
            bar.update(1)
    trajectory = np.array(explorer.trajectory)
    return ExploreResult(obs.step, kept, explorer.collisions, explorer.goals_abandoned, explorer.finished_reason,
                         time.perf_counter() - began, trajectory, explorer)


def open_writer(path, sim_params, attributes: dict, compression_level: int) -> ObservationWriter:
    sensor = sim_params.sensor
    return ObservationWriter(path, sensor.width, sensor.height, sensor.hfov, intrinsics(sensor.width, sensor.height, sensor.hfov),
                             {"depth_min": sensor.min_depth, "depth_max": sensor.max_depth, **attributes}, compression_level)
