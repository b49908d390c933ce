"""The GaussNav agent and its planner pieces: kernels vs their reference twins, the stop region, replanning
after a blocked step and the no-goal case in a hand-made world (real built-in simulator), the goals table,
and the tiny world's val episodes through the navigation command line with oracle_instance goals."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from steps import config as cfg
from steps.agents import gaussnav_params
from steps.agents.gaussnav import GOAL_COLUMNS, GaussNavAgent, GroundedGoal, oracle_goal_rows, read_goals_table
from steps.datasets.iin import Episode, Goal, ViewPoint, read_split
from steps.planning.grid import MapFrame
from steps.geometry import quat_from_yaw
from steps.navigation.__main__ import main as navigation_main
from steps.navigation.runner import read_metrics, run_episode
from steps.navmap import NavMap, make_navmap, navmap_params, save_navmap
from steps.planning.fmm import dilate
from steps.planning.goal import GoalRegionParams, goal_region, view_samples, view_share, view_share_reference
from steps.planning.motion import MotionModel, forward_ends, forward_ends_reference
from steps.sim.builtin import BuiltinSimulator
from steps.sim.factory import open_simulator
from steps.sim.params import simulator_params
from steps.world.files import ScenePaths
from steps.world.navgrid import NavGrid
from tests.conftest import REPO, TINY_CONFIG

CELL = 0.05
CONFIG = cfg.load(cfg.DEFAULT_CONFIG_PATH)


def test_forward_ends_match_the_reference():
    rng = np.random.default_rng(1)
    clear = rng.random((60, 70)) > 0.03
    frame = MapFrame(-1.0, -0.5, CELL, clear.shape)
    model = MotionModel(0.25, 30.0, CELL / 2)
    any_blocked = False
    for _ in range(20):
        x, z = rng.uniform(-0.8, 2.2), rng.uniform(-0.3, 2.2)
        yaws = rng.uniform(-math.pi, math.pi, 12)
        ends, blocked = forward_ends(clear, frame, x, z, yaws, model)
        ref_ends, ref_blocked = forward_ends_reference(clear, frame, x, z, yaws, model)
        np.testing.assert_allclose(ends, ref_ends, atol=1e-12)
        np.testing.assert_array_equal(blocked, ref_blocked)
        any_blocked |= bool(blocked.any())
    assert any_blocked  # the blocked branch was exercised


def test_view_share_matches_the_reference():
    rng = np.random.default_rng(2)
    blocking = rng.random((50, 50)) > 0.95
    frame = MapFrame(0.0, 0.0, CELL, blocking.shape)
    cells = np.argwhere(rng.random((50, 50)) > 0.97)
    targets = view_samples(np.array([1.0, 0.0, 1.1]), np.array([1.4, 0.8, 1.3]))
    fast = view_share(blocking, frame, cells, targets)
    np.testing.assert_allclose(fast, view_share_reference(blocking, frame, cells, targets))
    assert 0 < fast.mean() < 1


def test_goal_region_prefers_the_side_that_sees_the_object():
    """A box in a room with a tall screen along its left side: stop cells lie within max_distance,
    are traversible and reachable, and see the box (none behind the screen)."""
    shape = (80, 80)  # 4 m x 4 m
    frame = MapFrame(0.0, 0.0, CELL, shape)
    obstacle = np.zeros(shape, bool)
    box_min, box_max = np.array([1.8, 0.0, 1.8]), np.array([2.2, 0.8, 2.2])
    r0, c0 = frame.world_to_cell(1.8, 1.8)
    r1, c1 = frame.world_to_cell(2.2, 2.2)
    obstacle[r0 : r1 + 1, c0 : c1 + 1] = True  # the object itself
    sr, sc = frame.world_to_cell(1.4, 1.0)
    er, _ = frame.world_to_cell(1.4, 3.0)
    obstacle[sr:er, sc] = True  # a screen 0.4 m left of the box, from z = 1.0 to 3.0
    traversible = ~dilate(obstacle, 0.22 / CELL)
    params = GoalRegionParams(min_distance=0.0, max_distance=0.7, min_view_share=1.0, box_pad=2, fallback_slack=0.1)
    result = goal_region(traversible, obstacle, np.ones(shape, bool), frame, box_min, box_max, params)
    assert result.tier == "view" and result.region.any()
    assert (result.box_distance[result.region] <= 0.7 + 1e-9).all() and traversible[result.region].all()
    xs, _ = frame.cell_to_world(*np.nonzero(result.region))
    assert (xs > 1.4).all()  # nothing behind the screen
    unreachable = np.zeros(shape, bool)
    assert goal_region(traversible, obstacle, unreachable, frame, box_min, box_max, params).tier == "none"


# -- a hand-made world ---------------------------------------------------------------------------
ROOM = (4.0, 3.0)  # metres, x by z
BOX_MIN, BOX_MAX = np.array([3.3, 0.0, 1.35]), np.array([3.6, 0.8, 1.65])


def _grid_mask(frame: MapFrame, x0: float, z0: float, x1: float, z1: float) -> np.ndarray:
    rows, cols = np.mgrid[0 : frame.shape[0], 0 : frame.shape[1]]
    x, z = frame.cell_to_world(rows, cols)
    return (x >= x0) & (x <= x1) & (z >= z0) & (z <= z1)


def hand_made_world(tmp_path, pillar: bool):
    """(simulator, navmap, episode): a walled room with the goal object at its east end; the true
    world has a pillar on the straight line from the start that the agent's map lacks (``pillar``)."""
    frame = MapFrame(-0.5, -0.5, CELL, (81, 101))
    inside = _grid_mask(frame, 0.0, 0.0, ROOM[0], ROOM[1])
    walls = ~inside
    obj = _grid_mask(frame, BOX_MIN[0], BOX_MIN[2], BOX_MAX[0], BOX_MAX[2])
    truth_obstacles = walls | obj
    if pillar:
        truth_obstacles = truth_obstacles | _grid_mask(frame, 1.8, 1.3, 2.2, 1.7)
    navigable = ~dilate(truth_obstacles, 0.17 / CELL)
    grid = NavGrid(navigable, frame.origin_x, frame.origin_z, CELL, 0.0, 0.17, truth_obstacles)
    scene = ScenePaths(tmp_path, "Room")
    scene.scene_json.write_text(json.dumps({"objects": [{"object_id": 7, "category": "chair",
                                                         "aabb_min": BOX_MIN.tolist(), "aabb_max": BOX_MAX.tolist()}]}))
    sim = BuiltinSimulator(simulator_params(CONFIG), scene, grid=grid)
    map_obstacle = walls | obj
    free = inside & ~map_obstacle
    navmap = NavMap(map_obstacle, free, ~free & ~map_obstacle, free & ~dilate(map_obstacle, 0.17 / CELL),
                    free.copy(), np.zeros(frame.shape, bool), np.where(map_obstacle, 1.0, np.nan).astype(np.float32),
                    np.zeros(frame.shape, np.int32), frame.origin_x, frame.origin_z, CELL, 0.0, 0.17)
    points = []
    for x in np.arange(2.0, 4.01, 0.1):
        for z in np.arange(0.0, 3.01, 0.1):
            dx = max(BOX_MIN[0] - x, 0.0, x - BOX_MAX[0])
            dz = max(BOX_MIN[2] - z, 0.0, z - BOX_MAX[2])
            if math.hypot(dx, dz) <= 1.0 and grid.is_navigable(np.array([x, 0.0, z])):
                points.append(ViewPoint([float(x), 0.0, float(z)], [0.0, 0.0, 0.0, 1.0], 1.0))
    centre = (BOX_MIN + BOX_MAX) / 2
    goal = Goal(centre.tolist(), 7, "chair_7", "chair", 1.0, points, [])
    episode = Episode("0", "synthetic/Room.glb", "", [0.5, 0.0, 1.5], quat_from_yaw(-math.pi / 2).tolist(), 3.0, 3.0,
                      "chair", "7", 0, goal=goal)
    return sim, navmap, episode


def _goals(goal: GroundedGoal | None) -> dict:
    return {("Room", "0"): goal}


def test_replans_after_a_blocked_step_and_reaches_the_goal(tmp_path):
    sim, navmap, episode = hand_made_world(tmp_path, pillar=True)
    goal = GroundedGoal("oracle_instance", "7", "chair", (BOX_MIN + BOX_MAX) / 2, BOX_MIN, BOX_MAX)
    agent = GaussNavAgent(gaussnav_params(CONFIG), sim.params, navmap, _goals(goal))
    result = run_episode(sim, agent, episode)
    record = agent.records[-1]
    assert result.metrics.collisions >= 1 and record["replans"] >= 1  # it walked into the unmapped pillar
    assert result.metrics.success == 1.0 and record["stop_reason"] == "arrived"
    first_blocked = next(s for s in result.trajectory if s["collided"])
    # stopped at the pillar (x 1.8) less the agent's radius, within one navigable cell, on the straight line
    assert first_blocked["x"] == pytest.approx(1.8 - 0.17, abs=CELL / 2) and first_blocked["z"] == pytest.approx(1.5)
    after = [s for s in result.trajectory if s["step"] > first_blocked["step"]]
    assert sum(s["collided"] for s in after) <= 2  # the replanned path goes around it
    # Without the pillar the same episode is collision-free and shorter.
    sim2, navmap2, episode2 = hand_made_world(tmp_path, pillar=False)
    agent2 = GaussNavAgent(gaussnav_params(CONFIG), sim2.params, navmap2, _goals(goal))
    clean = run_episode(sim2, agent2, episode2)
    assert clean.metrics.success == 1.0 and clean.metrics.collisions == 0
    assert clean.metrics.path_length < result.metrics.path_length
    # Straight there: the path ends at the first step into the stop region (within 0.7 m of the box),
    # which lies farther than the nearest view point (within 1.0 m): SPL 0.80 here.
    assert clean.metrics.spl > 0.75 and clean.metrics.num_steps <= 12


def test_no_goal_stops_at_once(tmp_path):
    sim, navmap, episode = hand_made_world(tmp_path, pillar=False)
    agent = GaussNavAgent(gaussnav_params(CONFIG), sim.params, navmap, _goals(None))
    result = run_episode(sim, agent, episode)
    assert result.metrics.num_steps == 1 and result.metrics.stop_called and result.metrics.success == 0.0
    assert agent.records[-1]["stop_reason"] == "no goal" and agent.records[-1]["goal_source"] == "none"
    missing = GaussNavAgent(gaussnav_params(CONFIG), sim.params, navmap, {})
    with pytest.raises(ValueError, match="no row for scene Room episode 0"):
        run_episode(sim, missing, episode)


def test_goals_table(tmp_path):
    rows = [{c: math.nan for c in GOAL_COLUMNS} for _ in range(3)]
    for i, row in enumerate(rows):
        row.update(scene="S", episode_id=str(i), instance=str(i), category="chair")
    rows[0].update(goal_source="match", center_x=1.0, center_y=0.5, center_z=2.0, box_min_x=0.8, box_min_y=0.0,
                   box_min_z=1.7, box_max_x=1.2, box_max_y=1.0, box_max_z=2.3)
    rows[1].update(goal_source="none")
    rows[2].update(goal_source="oracle_goal", center_x=3.0, center_y=0.5, center_z=1.0)  # a centre without a box
    path = tmp_path / "goals.csv"
    pd.DataFrame(rows).to_csv(path, index=False)
    goals = read_goals_table(path)
    assert goals[("S", "1")] is None
    np.testing.assert_allclose(goals[("S", "0")].box_max, [1.2, 1.0, 2.3])
    np.testing.assert_allclose(goals[("S", "2")].box_min, goals[("S", "2")].center)
    rows[1]["goal_source"] = "guess"
    pd.DataFrame(rows).to_csv(path, index=False)
    with pytest.raises(ValueError, match="goal_source 'guess'"):
        read_goals_table(path)


def test_tiny_val_episodes_with_oracle_instance_goals(tiny_world, tiny_map_rule, tiny_exploration, tmp_path):
    """The navigation command line with --agent gaussnav on the tiny world: goals from the true boxes."""
    config = tiny_world.config
    navmap_path = tmp_path / "navmap.npz"
    save_navmap(navmap_path, make_navmap(tiny_map_rule / "gaussians.pt", tiny_exploration / "observations.h5",
                                         navmap_params(config), config["agent"]["radius"]))
    episodes = read_split(tiny_world.episodes_root, tiny_world.split)[tiny_world.scene].episodes
    sim = open_simulator(simulator_params(config), episodes[0], tiny_world.scene_paths.directory)
    try:
        rows = oracle_goal_rows(episodes, sim.semantic_objects())
    finally:
        sim.close()
    goals_path = tmp_path / "goals.csv"
    pd.DataFrame(rows).to_csv(goals_path, index=False)
    common = ["--episodes-root", str(tiny_world.episodes_root), "--split", tiny_world.split,
              "--scene-dir", str(tiny_world.scene_paths.directory), "--agent", "gaussnav",
              "--navmap", str(navmap_path), "--configfile", str(REPO / "config" / "config.yaml"), str(TINY_CONFIG)]
    out = ["--out-metrics", str(tmp_path / "m.csv"), "--out-trajectories", str(tmp_path / "t.csv"),
           "--out-agent", str(tmp_path / "a.csv")]
    assert navigation_main(common + ["--goals", str(goals_path)] + out) == 0
    metrics = read_metrics(tmp_path / "m.csv")
    records = pd.read_csv(tmp_path / "a.csv")
    assert len(metrics) == len(episodes) == len(records)
    # Measured on the tiny map (a sparse one: downsample 8, ~33 frames, navmap IoU ~0.76): 5 of 5 with SPL 0.82
    # under the grid geodesic, 3 of 5 with SPL 0.43 under the exact one (success within 0.1 m of a view point from
    # the continuous position). The default val maps give 60 of 60 (docs/navigation.md); this catches a broken agent.
    assert metrics["success"].mean() >= 0.6
    assert metrics["spl"].mean() >= 0.3
    assert set(records["goal_source"]) == {"oracle_instance"}
    # A goals table that misses an episode is refused before anything runs.
    pd.DataFrame(rows[1:]).to_csv(tmp_path / "short.csv", index=False)
    assert navigation_main(common + ["--goals", str(tmp_path / "short.csv"), "--out-metrics", str(tmp_path / "m2.csv"),
                                     "--out-trajectories", str(tmp_path / "t2.csv")]) == 2
    assert not (tmp_path / "m2.csv").exists()


class ScriptedVerifier:
    """Stands in for steps.agents.verify.GoalVerifier (whose real DISK + LightGlue scoring is tested in
    tests/test_verify.py): returns the scripted inlier counts in turn and keeps the frames it saw."""

    def __init__(self, scores, max_candidates=3, min_inliers=30):
        from steps.agents.verify import VerifyParams

        self.params = VerifyParams(True, min_inliers, max_candidates, 320)
        self.scores = list(scores)
        self.frames = []

    def score(self, episode_id, rgb):
        self.frames.append((episode_id, rgb))
        return self.scores.pop(0)


DECOY_MIN, DECOY_MAX = np.array([0.3, 0.0, 2.4]), np.array([0.6, 0.8, 2.7])  # a same-category box in the west


def _verifying_agent(tmp_path, scores, max_candidates):
    sim, navmap, episode = hand_made_world(tmp_path, pillar=False)
    decoy = GroundedGoal("match", "3", "chair", (DECOY_MIN + DECOY_MAX) / 2, DECOY_MIN, DECOY_MAX)
    true = GroundedGoal("match", "5", "chair", (BOX_MIN + BOX_MAX) / 2, BOX_MIN, BOX_MAX)
    verifier = ScriptedVerifier(scores, max_candidates)
    agent = GaussNavAgent(gaussnav_params(CONFIG), sim.params, navmap, _goals(decoy), {("Room", "0"): [decoy, true]},
                          verifier, observe=lambda: np.zeros((4, 4, 3), np.uint8))
    return sim, agent, episode, verifier


def test_verification_falls_back_to_the_next_ranked_candidate(tmp_path):
    # Rank 0 (the matcher's pick) is a decoy; verification rejects it and the agent goes on to rank 1,
    # the last candidate, which it accepts unverified.
    sim, agent, episode, verifier = _verifying_agent(tmp_path, [5], max_candidates=3)
    result = run_episode(sim, agent, episode)
    record = agent.records[-1]
    assert result.metrics.success == 1.0 and record["stop_reason"] == "last_candidate"
    assert record["verify_scores"] == "5" and record["final_rank"] == 1 and record["final_instance"] == "5"
    assert len(verifier.frames) == 1 and verifier.frames[0][0] == "0"
    # A verified rank 0 stops at the decoy (a failure here, by design of the script) ...
    sim, agent, episode, verifier = _verifying_agent(tmp_path, [80], max_candidates=3)
    result = run_episode(sim, agent, episode)
    assert result.metrics.success == 0.0 and agent.records[-1]["stop_reason"] == "verified"
    assert agent.records[-1]["final_rank"] == 0
    # ... and with max_candidates 1 nothing is verified: the paper's agent.
    sim, agent, episode, verifier = _verifying_agent(tmp_path, [], max_candidates=1)
    result = run_episode(sim, agent, episode)
    assert agent.records[-1]["stop_reason"] == "arrived" and verifier.frames == [] and result.metrics.success == 0.0
    with pytest.raises(ValueError, match="rank 0 is instance 5"):
        bad = GaussNavAgent(gaussnav_params(CONFIG), sim.params, agent.navmap, _goals(agent.goals[("Room", "0")]),
                            {("Room", "0"): [agent.candidates[("Room", "0")][1]]}, verifier, observe=lambda: None)
        run_episode(sim, bad, episode)
