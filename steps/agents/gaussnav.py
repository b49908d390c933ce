"""The GaussNav agent (paper, "Gaussian Navigation" / "Path Planning"): plan on the navigation map
from the Semantic Gaussians to a stop region near the grounded goal object, act with discrete actions.

Per episode it gets one row of the grounding stage's goals table (:func:`read_goals_table`): the
goal object's box, or no goal. It never reads the episode's view points (the oracle does).

- No goal (``goal_source`` "none" or no centre): STOP at once.
- Otherwise, on its own copy of the map (``navmap.npz``): obstacles dilated by the agent radius
  plus ``obstacle_margin`` give the traversible cells; the stop region near the box comes from
  :func:`steps.planning.goal.goal_region` (reachable cells within ``goal.max_distance`` of the box,
  preferring those whose view of it is unobstructed); the FMM distance field to the region
  (:func:`steps.planning.fmm.distance_field`) drives the actions: the forward-step end (over the
  headings reachable by turning) with the lowest field value that gains ``min_progress`` and crosses
  no obstacle on the ``clear`` map (agent radius plus ``step_margin``), turning towards it or moving
  (:func:`steps.planning.motion.greedy_action`); a breadth-first action search where no heading gains.
- After a blocked forward step the cells ahead are marked as obstacles (``blocked_ahead``,
  ``blocked_half_width``) and everything is replanned.
- If no cell within ``goal.max_distance`` of the box is reachable on the map (or the agent is cut
  off), the plan is relaxed: level 1 lets the path cross unknown cells, level 2 also drops the
  margin; at the last level the region may be the nearest reachable cells to the box.
- In the region: turn to face the box centre (within half a turn) and STOP; with
  ``navigation.verify.enabled`` first match the live frame against the goal image
  (:mod:`.verify`) and, below ``min_inliers``, go on to the next instance of the match ranking
  (``goal_candidates.csv``), at most ``max_candidates`` in all.

Needs no images (``uses_observations = False``): poses come with every observation; the verifier
asks for the live frame (``observe``) only at a stop spot.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from ..datasets.iin import Episode
from ..geometry import yaw_from_quat
from ..navmap.store import NavMap
from ..planning.fmm import dilate, distance_field
from ..planning.goal import GoalRegion, GoalRegionParams, goal_region
from ..planning.motion import FORWARD, LEFT, RIGHT, MotionModel, greedy_action, mark_blocked_ahead, search_actions
from ..sim.interface import Action, Observation, SemanticObject, SimulatorParams
from .verify import GoalVerifier, VerifyParams

log = logging.getLogger("steps.agents.gaussnav")

GOAL_COLUMNS = ("scene", "episode_id", "goal_source", "instance", "category", "center_x", "center_y", "center_z",
                "box_min_x", "box_min_y", "box_min_z", "box_max_x", "box_max_y", "box_max_z")
GOAL_SOURCES = ("match", "oracle_instance", "oracle_goal", "none")
RECORD_COLUMNS = ("scene", "episode_id", "goal_source", "stop_reason", "region_tier", "plan_level", "replans",
                  "searches", "collisions", "spot_x", "spot_z", "spot_box_distance", "spot_view_share",
                  "verify_scores", "final_rank", "final_instance")
MAX_LEVEL = 2
GOOD_TIERS = ("view", "partial_view", "no_view")  # a stop region within goal.max_distance of the box


@dataclass(frozen=True)
class GaussNavParams:
    """The ``navigation:`` config section (no defaults here: the schema has them)."""

    obstacle_margin: float  # metres added to the agent radius when dilating obstacles for planning
    step_margin: float  # metres added to the agent radius for the forward-step collision check
    min_progress: float  # metres of field a chosen forward step must gain
    search_expansions: int  # states the fallback action search may expand
    blocked_ahead: tuple[float, float]  # metres ahead marked as obstacle after a blocked forward step
    blocked_half_width: float  # metres either side of the heading marked then
    max_collisions: int  # blocked steps after which the agent gives up (STOP)
    face_goal: bool  # turn to face the goal object before STOP
    goal: GoalRegionParams
    verify: VerifyParams  # verification on arrival and the fallbacks (off: the paper's agent)


@dataclass(frozen=True)
class GroundedGoal:
    """One row of the goals table: the goal object the grounding stage found (world metres)."""

    source: str  # one of GOAL_SOURCES
    instance: str  # the grounding's instance id (or the true object id for oracle rows)
    category: str
    center: np.ndarray  # [3]
    box_min: np.ndarray  # [3]
    box_max: np.ndarray  # [3]


def _goal_from_row(row: dict, where: str) -> GroundedGoal | None:
    source = str(row["goal_source"])
    if source not in GOAL_SOURCES:
        raise ValueError(f"{where}: goal_source {source!r} is not one of {GOAL_SOURCES}")
    center = np.array([row["center_x"], row["center_y"], row["center_z"]], np.float64)
    if source == "none" or not np.isfinite(center).all():
        return None
    lo = np.array([row["box_min_x"], row["box_min_y"], row["box_min_z"]], np.float64)
    hi = np.array([row["box_max_x"], row["box_max_y"], row["box_max_z"]], np.float64)
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        lo, hi = center.copy(), center.copy()  # a point goal
    return GroundedGoal(source, str(row["instance"]), str(row["category"]), center, np.minimum(lo, hi), np.maximum(lo, hi))


def read_goals_table(path: Path | str) -> dict[tuple[str, str], GroundedGoal | None]:
    """``(scene, episode_id) -> goal`` (None: no goal found) from a goals CSV (:data:`GOAL_COLUMNS`)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: goals table does not exist")
    table = pd.read_csv(path, dtype={"scene": str, "episode_id": str, "instance": str, "category": str,
                                     "goal_source": str}, keep_default_na=False, na_values=[""])
    missing = [c for c in GOAL_COLUMNS if c not in table.columns]
    if missing:
        raise ValueError(f"{path}: columns {missing} are missing")
    out: dict[tuple[str, str], GroundedGoal | None] = {}
    for i, row in enumerate(table.to_dict("records")):
        key = (str(row["scene"]), str(row["episode_id"]))
        if key in out:
            raise ValueError(f"{path}: two rows for scene {key[0]} episode {key[1]}")
        out[key] = _goal_from_row(row, f"{path} row {i + 2}")
    return out


def read_candidates_table(path: Path | str) -> dict[tuple[str, str], list[GroundedGoal]]:
    """``(scene, episode_id) -> goals by rank`` from a ``goal_candidates.csv`` (the grounding stage's
    ranked instances; rank 0 is the goals table's goal)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: goal candidates table does not exist")
    table = pd.read_csv(path, dtype={"scene": str, "episode_id": str, "instance": str, "category": str,
                                     "goal_source": str}, keep_default_na=False, na_values=[""])
    missing = [c for c in ("rank", *GOAL_COLUMNS) if c not in table.columns]
    if missing:
        raise ValueError(f"{path}: columns {missing} are missing")
    out: dict[tuple[str, str], list[GroundedGoal]] = {}
    for row in table.sort_values(["scene", "episode_id", "rank"], kind="stable").to_dict("records"):
        key = (str(row["scene"]), str(row["episode_id"]))
        ranked = out.setdefault(key, [])
        if int(row["rank"]) != len(ranked):
            raise ValueError(f"{path}: scene {key[0]} episode {key[1]} has ranks that are not 0, 1, 2, ...")
        goal = _goal_from_row(row, f"{path} ({key[0]}, {key[1]}, rank {row['rank']})")
        if goal is None:
            raise ValueError(f"{path}: scene {key[0]} episode {key[1]} rank {row['rank']} has no goal")
        ranked.append(goal)
    return out


def oracle_goal_rows(episodes: list[Episode], objects: dict[int, SemanticObject]) -> list[dict]:
    """Evaluation only: an "oracle_instance" goals table from the true boxes of each episode's goal
    object (``Simulator.semantic_objects()``), for measuring navigation apart from matching."""
    rows = []
    for e in episodes:
        obj = objects.get(int(e.goal_object_id))
        row = {"scene": e.scene_name, "episode_id": e.episode_id, "category": e.object_category}
        if obj is None:
            row.update(goal_source="none", instance="", **{c: math.nan for c in GOAL_COLUMNS[5:]})
        else:
            lo, hi = obj.center - obj.size / 2, obj.center + obj.size / 2
            row.update(goal_source="oracle_instance", instance=str(obj.object_id),
                       center_x=obj.center[0], center_y=obj.center[1], center_z=obj.center[2],
                       box_min_x=lo[0], box_min_y=lo[1], box_min_z=lo[2], box_max_x=hi[0], box_max_y=hi[1],
                       box_max_z=hi[2])
        rows.append({c: row[c] for c in GOAL_COLUMNS})
    return rows


@dataclass
class _Episode:
    """The planner's state in one episode."""

    goal: GroundedGoal
    obstacle: np.ndarray  # bool [R, C], the map's obstacles plus the cells marked after collisions
    level: int = 0
    traversible: np.ndarray | None = None  # bool [R, C]
    clear: np.ndarray | None = None  # bool [R, C]
    region: GoalRegion | None = None
    distance: np.ndarray | None = None  # float64 [R, C], FMM metres to the region
    plan: list[str] = field(default_factory=list)


class GaussNavAgent:
    """``GaussNavAgent(params, sim_params, navmap, goals)``; ``records`` holds one row per episode."""

    uses_observations = False

    def __init__(self, params: GaussNavParams, sim_params: SimulatorParams, navmap: NavMap,
                 goals: dict[tuple[str, str], GroundedGoal | None],
                 candidates: dict[tuple[str, str], list[GroundedGoal]] | None = None,
                 verifier: GoalVerifier | None = None, observe: Callable[[], np.ndarray] | None = None):
        if verifier is not None and (candidates is None or observe is None):
            raise ValueError("a verifying GaussNav agent needs the goal candidates and a live RGB frame (observe)")
        self.params = params
        self.verifier = verifier
        self.candidates = candidates or {}
        self.observe = observe
        self._ranked: list[GroundedGoal] = []
        self._rank = 0
        self._scores: list[int] = []
        self.sim_params = sim_params
        self.navmap = navmap
        self.goals = goals
        self.frame = navmap.frame
        self.model = MotionModel(sim_params.forward_step, sim_params.turn_angle, navmap.cell / 2)
        self.records: list[dict] = []
        self._episode: _Episode | None = None
        self._record: dict = {}
        self._last: str | None = None
        self._dilated: dict[tuple[int, float], np.ndarray] = {}

    # -- Agent protocol ------------------------------------------------------------------------
    def reset(self, episode: Episode, observation: Observation) -> None:
        key = (episode.scene_name, str(episode.episode_id))
        if key not in self.goals:
            raise ValueError(f"the goals table has no row for scene {key[0]} episode {key[1]}")
        goal = self.goals[key]
        self._record = {c: "" for c in RECORD_COLUMNS}
        self._record.update(scene=key[0], episode_id=key[1], goal_source=goal.source if goal else "none",
                            plan_level=0, replans=0, searches=0, collisions=0, spot_x=math.nan, spot_z=math.nan,
                            spot_box_distance=math.nan, spot_view_share=math.nan, verify_scores="", final_rank=0,
                            final_instance=goal.instance if goal else "")
        self.records.append(self._record)
        self._last = None
        self._episode = None
        self._rank, self._scores = 0, []
        self._ranked = self.candidates.get(key, []) if self.verifier is not None and goal is not None else []
        if self._ranked and self._ranked[0].instance != goal.instance:
            raise ValueError(f"scene {key[0]} episode {key[1]}: the candidates' rank 0 is instance "
                             f"{self._ranked[0].instance}, the goals table's goal {goal.instance}")
        if goal is not None:
            self._episode = _Episode(goal, self.navmap.obstacle.copy())
            self._replan(observation.state.position)

    def act(self, observation: Observation) -> Action:
        action = self._decide(observation)
        self._last = action
        if action == Action.STOP.label:
            return Action.STOP
        return Action.parse(action)

    # -- planning ------------------------------------------------------------------------------
    def _dilate(self, obstacle: np.ndarray, metres: float, fresh: bool) -> np.ndarray:
        """Obstacles dilated by ``metres``; the map's own (unmarked) dilations are cached per scene."""
        if fresh:
            return dilate(obstacle, metres / self.frame.cell)
        key = (0, round(metres, 6))
        if key not in self._dilated:
            self._dilated[key] = dilate(obstacle, metres / self.frame.cell)
        return self._dilated[key]

    def _maps(self, ep: _Episode, position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(traversible, clear) at the episode's relaxation level, the agent's own footprint freed."""
        p, radius = self.params, self.sim_params.agent_radius
        fresh = self._record["collisions"] > 0
        margin = p.obstacle_margin if ep.level < 2 else 0.0
        known = self.navmap.free if ep.level == 0 else ~ep.obstacle
        traversible = known & ~self._dilate(ep.obstacle, radius + margin, fresh)
        clear = ~self._dilate(ep.obstacle, radius + (p.step_margin if ep.level < 2 else 0.0), fresh)
        # The agent stands where it stands: connect its cell to the plan (map errors put it in the margin).
        cell = self._cell(float(position[0]), float(position[2]))
        if cell is not None:
            row, col = cell
            around = np.zeros(self.frame.shape, np.uint8)
            cv2.circle(around, (int(col), int(row)), int(math.ceil((radius + margin) / self.frame.cell)), 1, -1)
            footprint = around.astype(bool) & ~ep.obstacle & clear
            footprint[row, col] = True
            traversible = traversible | footprint
            clear = clear.copy()
            clear[row, col] = True
        return traversible, clear

    def _cell(self, x: float, z: float) -> tuple[int, int] | None:
        """The map cell under world (x, z) (nearest), or None outside the map."""
        f = self.frame
        row, col = int(round((z - f.origin_z) / f.cell)), int(round((x - f.origin_x) / f.cell))
        return (row, col) if 0 <= row < f.shape[0] and 0 <= col < f.shape[1] else None

    def _replan(self, position: np.ndarray) -> None:
        """Maps, stop region and field for the current obstacles; relax the level until the region is reachable."""
        ep = self._episode
        ep.plan = []
        cell = self._cell(float(position[0]), float(position[2]))
        while True:
            ep.traversible, ep.clear = self._maps(ep, position)
            reachable = np.zeros(self.frame.shape, bool)
            if cell is not None:  # 4-connected, as the FMM's neighbourhood
                _, labels = cv2.connectedComponents(ep.traversible.astype(np.uint8), connectivity=4)
                reachable = labels == labels[cell]
            ep.region = goal_region(ep.traversible, ep.obstacle, reachable, self.frame, ep.goal.box_min,
                                    ep.goal.box_max, self.params.goal)
            ep.distance = distance_field(ep.traversible, ep.region.region, self.frame.cell)
            reachable_goal = cell is not None and np.isfinite(ep.distance[cell]) and ep.region.tier in GOOD_TIERS
            if reachable_goal or ep.level >= MAX_LEVEL:
                break
            ep.level += 1  # the goal's surroundings are out of reach on this map: relax it
        self._record.update(region_tier=ep.region.tier, plan_level=ep.level)

    def _arrived(self, x: float, z: float) -> bool:
        cell = self._cell(x, z)
        if cell is None or not self._episode.region.region[cell]:
            return False
        wx, wz = self.frame.cell_to_world(*cell)
        self._record.update(spot_x=float(wx), spot_z=float(wz), spot_box_distance=float(self._episode.region.box_distance[cell]),
                            spot_view_share=float(self._episode.region.view_share[cell]))
        return True

    def _facing_action(self, position: np.ndarray, yaw: float) -> str | None:
        centre = self._episode.goal.center
        target = math.atan2(-(centre[0] - position[0]), -(centre[2] - position[2]))
        error = math.remainder(target - yaw, 2 * math.pi)
        half_turn = math.radians(self.sim_params.turn_angle) / 2
        if error > half_turn + 1e-9:
            return LEFT
        if error < -half_turn - 1e-9:
            return RIGHT
        return None

    def _verify_or_switch(self, position: np.ndarray) -> str | None:
        """At a candidate's stop spot, facing it: verify when a fallback remains; on failure switch
        the episode to the next-ranked candidate (keeping the obstacles marked so far) and return
        None, else the stop reason: "arrived" (nothing to verify), "verified", or "last_candidate"
        (the fallbacks are spent: the last one is accepted unverified)."""
        limit = min(len(self._ranked), self.verifier.params.max_candidates) if self.verifier is not None else 0
        if self._rank + 1 >= limit:
            return "last_candidate" if self._scores else "arrived"
        score = self.verifier.score(self._record["episode_id"], self.observe())
        self._scores.append(score)
        self._record["verify_scores"] = ";".join(str(v) for v in self._scores)
        if score >= self.verifier.params.min_inliers:
            return "verified"
        self._rank += 1
        goal = self._ranked[self._rank]
        self._record.update(final_rank=self._rank, final_instance=goal.instance)
        self._episode = _Episode(goal, self._episode.obstacle)
        self._replan(position)
        return None

    def _decide_after_switch(self, obs: Observation) -> str:
        """The first action towards the new candidate (it may be at hand: then verify it at once)."""
        self._last = None  # the switch is no step: no collision to read from this observation
        return self._decide(obs)

    def _stop(self, reason: str) -> str:
        self._record["stop_reason"] = reason
        return Action.STOP.label

    def _decide(self, obs: Observation) -> str:
        ep = self._episode
        if ep is None:
            return self._stop("no goal")
        p = self.params
        position = obs.state.position
        yaw = yaw_from_quat(obs.state.rotation)
        x, z = float(position[0]), float(position[2])
        if self._last == FORWARD and obs.collided:
            self._record["collisions"] += 1
            if self._record["collisions"] > p.max_collisions:
                return self._stop("collisions")
            mark_blocked_ahead(ep.obstacle, self.frame, x, z, yaw, p.blocked_ahead[0], p.blocked_ahead[1],
                               p.blocked_half_width)
            self._record["replans"] += 1
            self._replan(position)
        if ep.plan and not self._arrived(x, z):
            return ep.plan.pop(0)
        for _ in range(MAX_LEVEL + 1):
            if self._arrived(x, z):
                ep.plan = []
                turn = self._facing_action(position, yaw) if p.face_goal else None
                if turn is not None:
                    return turn
                stop_reason = self._verify_or_switch(position)
                if stop_reason is not None:
                    return self._stop(stop_reason)
                return self._decide_after_switch(obs)
            action = greedy_action(ep.distance, ep.clear, self.frame, x, z, yaw, self.model, p.min_progress)
            if action is not None:
                return action
            self._record["searches"] += 1
            plan = search_actions(ep.distance, ep.clear, ep.region.region, self.frame, x, z, yaw, self.model,
                                  p.min_progress, p.search_expansions)
            if plan:
                ep.plan = plan[1:]
                return plan[0]
            if ep.level >= MAX_LEVEL:
                break
            ep.level += 1
            self._replan(position)
        return self._stop("stuck")


def load_gaussnav_agent(params: GaussNavParams, sim_params: SimulatorParams, navmap_path: Path,
                        goals_path: Path, candidates_path: Path | None = None, verifier: GoalVerifier | None = None,
                        observe: Callable[[], np.ndarray] | None = None) -> GaussNavAgent:
    from ..navmap.store import load_navmap

    candidates = read_candidates_table(candidates_path) if verifier is not None else None
    return GaussNavAgent(params, sim_params, load_navmap(navmap_path), read_goals_table(goals_path), candidates,
                         verifier, observe)
