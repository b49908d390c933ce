"""Frontier exploration, its planner pieces and the observation store."""

from __future__ import annotations

import json
import math

import h5py
import numpy as np
import pytest

from steps.explore.frontier import ESCAPE_BACK, LOOP_RADIUS, LOOP_STEPS, ROUTE_SAME, FrontierExplorer
from steps.explore.occupancy import ExplorationMaps, OccupancyParams, back_project
from steps.explore.run import FrameSelector, KeepParams
from steps.explore.store import Frame, ObservationFileError, ObservationReader, ObservationWriter
from steps.geometry import intrinsics, pose_matrix, quat_from_yaw
from steps.planning.fmm import action_towards, distance_field, select_waypoint
from steps.sim.interface import SemanticObject
from steps.world.render import MeshObject, MeshRenderer
from steps.world.mesh import box
from steps.world.navgrid import NavGrid


# ----------------------------------------------------------------------------- store

def _frames(n: int, h: int = 12, w: int = 10) -> list[Frame]:
    rng = np.random.default_rng(0)
    return [Frame(rng.integers(0, 255, (h, w, 3), dtype=np.uint8), rng.uniform(0.5, 5, (h, w)).astype(np.float32),
                  rng.integers(0, 40, (h, w), dtype=np.int32), pose_matrix(rng.normal(size=3), quat_from_yaw(float(i))), 3 * i)
            for i in range(n)]


OBJECTS = {3: SemanticObject(3, "chair", np.array([1.0, 0.5, 2.0]), np.array([0.5, 1.0, 0.5])),
           7: SemanticObject(7, "wall", np.zeros(3), np.array([4.0, 2.6, 0.1]))}


def _writer(path, h=12, w=10):
    writer = ObservationWriter(path, w, h, 42.0, intrinsics(w, h, 42.0), {"scene": "S", "config": {"a": 1}})
    writer.set_semantic_objects(OBJECTS)
    return writer


def test_store_round_trips(tmp_path):
    path = tmp_path / "obs.h5"
    frames = _frames(5)
    with _writer(path) as writer:
        for f in frames:
            writer.append(f)
    with ObservationReader(path) as reader:
        assert len(reader) == 5 and reader.width == 10 and reader.height == 12 and reader.hfov == 42.0
        assert reader.attribute("config") == {"a": 1} and reader.attribute("scene") == "S"
        np.testing.assert_array_equal(reader.intrinsics, intrinsics(10, 12, 42.0))
        for a, b in zip(reader, frames):
            np.testing.assert_array_equal(a.rgb, b.rgb)
            np.testing.assert_array_equal(a.depth, b.depth)
            np.testing.assert_array_equal(a.semantic, b.semantic)
            np.testing.assert_array_equal(a.c2w, b.c2w)
            assert a.step == b.step
        assert reader.semantic_categories() == {3: "chair", 7: "wall"}
        centre, size = reader.true_object_boxes()[3]
        np.testing.assert_array_equal(centre, [1.0, 0.5, 2.0]) and np.testing.assert_array_equal(size, [0.5, 1.0, 0.5])
    with h5py.File(path) as f:
        assert f["frames/rgb"].compression == "gzip" and f["frames/rgb"].chunks[0] == 1


def test_killed_writer_leaves_nothing_trusted(tmp_path):
    path = tmp_path / "obs.h5"
    writer = _writer(path)
    writer.append(_frames(1)[0])
    writer.file.flush()
    assert not path.exists()  # frames so far live in obs.h5.tmp
    with pytest.raises(ObservationFileError, match="does not exist"):
        ObservationReader(path)
    with pytest.raises(ObservationFileError, match="incomplete"):
        ObservationReader(writer.tmp)  # a killed run's temporary file is refused too
    writer.abort()
    assert not writer.tmp.exists()
    with pytest.raises(RuntimeError):
        with _writer(path) as w:
            w.append(_frames(1)[0])
            raise RuntimeError("stage failed")
    assert not path.exists() and not list(tmp_path.iterdir())


def test_truncated_or_corrupt_files_name_the_file(tmp_path):
    path = tmp_path / "obs.h5"
    with _writer(path) as writer:
        for f in _frames(3):
            writer.append(f)
    data = path.read_bytes()
    truncated = tmp_path / "truncated.h5"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(ObservationFileError, match="truncated.h5"):
        with ObservationReader(truncated) as reader:
            [reader[i] for i in range(len(reader))]
    garbage = tmp_path / "garbage.h5"
    garbage.write_bytes(b"not hdf5 at all")
    with pytest.raises(ObservationFileError, match="garbage.h5: not a readable HDF5"):
        ObservationReader(garbage)
    with h5py.File(path, "a") as f:
        del f["frames/step"]
    with pytest.raises(ObservationFileError, match="'frames/step' is missing"):
        ObservationReader(path)


# ----------------------------------------------------------------------------- mapping and planning

def test_back_projection_lands_on_the_geometry():
    wall = MeshObject(1, [box((20, 20, 0.1), (0, 0, -3.05), 0)], [np.full((8, 8, 3), 120, np.uint8)])
    renderer = MeshRenderer([wall])
    c2w = pose_matrix(np.array([0.2, 1.3, 0.1]), quat_from_yaw(0.4))
    out = renderer.render(c2w, 48, 64, 42.0)
    points, _ = back_project(out.depth, c2w, 42.0)
    np.testing.assert_allclose(points[:, 2], -3.0, atol=2e-3)  # the wall's front face
    renderer.release()


def test_fmm_distance_and_waypoints():
    free = np.ones((60, 60), bool)
    free[10:50, 30] = False  # a wall with gaps at both ends
    goal = np.zeros_like(free)
    goal[30, 50] = True
    field = distance_field(free, goal, 0.05)
    assert field[30, 50] == 0 and np.isinf(field[20, 30])
    # Open space: close to Euclidean; around the wall: longer than the straight line.
    assert field[30, 45] == pytest.approx(0.25, abs=0.04)
    straight = 0.05 * 40
    assert field[30, 10] > straight + 0.2
    waypoint = select_waypoint(field, free, (30, 10), 5)
    assert waypoint is not None and field[waypoint] < field[30, 10]
    # Turning: a target to the left (smaller column = -x) of an agent looking along -z (up the rows).
    assert action_towards(0.0, (30, 30), (20, 20), 30.0) == "turn_left"
    assert action_towards(0.0, (30, 30), (20, 40), 30.0) == "turn_right"
    assert action_towards(0.0, (30, 30), (20, 30), 30.0) == "move_forward"
    assert action_towards(math.pi / 2, (30, 30), (30, 20), 30.0) == "move_forward"


def test_frame_selection_modes():
    poses = [pose_matrix(np.array([0.1 * i, 0, 0]), quat_from_yaw(0.0)) for i in range(10)]
    every = FrameSelector(KeepParams(mode="every", every_k=1, min_translation=0.4, min_rotation=50.0))
    assert all(every.keep(i, p) for i, p in enumerate(poses))
    k3 = FrameSelector(KeepParams(mode="every_k", every_k=3, min_translation=0.4, min_rotation=50.0))
    assert [i for i, p in enumerate(poses) if k3.keep(i, p)] == [0, 3, 6, 9]
    moved = FrameSelector(KeepParams(mode="pose_change", every_k=1, min_translation=0.25, min_rotation=50))
    assert [i for i, p in enumerate(poses) if moved.keep(i, p)] == [0, 3, 6, 9]
    turned = FrameSelector(KeepParams(mode="pose_change", every_k=1, min_translation=1.0, min_rotation=50))
    spins = [pose_matrix(np.zeros(3), quat_from_yaw(math.radians(30 * i))) for i in range(6)]
    assert [i for i, p in enumerate(spins) if turned.keep(i, p)] == [0, 2, 4]
    with pytest.raises(ValueError, match="explore.keep.mode"):
        KeepParams(mode="sometimes", every_k=1, min_translation=0.4, min_rotation=50.0)


def test_frame_selection_keeps_frames_that_see_new_floor():
    """A spin in place at 30 degrees a turn with a 42-degree camera: keeping every second frame (the
    50-degree rule) leaves wedges of floor only the dropped frames saw; ``min_new_area`` keeps those
    frames, so the kept frames see what all frames saw (real renderer, real depth carving)."""
    floor = MeshObject(1, [box((8, 0.1, 8), (0, -0.05, 0), 0)], [np.full((8, 8, 3), 120, np.uint8)])
    walls = MeshObject(2, [box((8, 2.6, 0.1), (0, 1.3, z), 0) for z in (-4.05, 4.05)]
                       + [box((0.1, 2.6, 8), (x, 1.3, 0), 0) for x in (-4.05, 4.05)], [np.full((8, 8, 3), 90, np.uint8)])
    renderer = MeshRenderer([floor, walls])
    params = OccupancyParams(cell=0.05, size_m=12.0, obstacle_band=(0.35, 0.85), pixel_stride=4, min_depth=0.5, max_depth=5.0)
    maps = ExplorationMaps(params, np.zeros(3), floor_height=0.0)
    poses = [pose_matrix(np.array([0.0, 1.31, 0.0]), quat_from_yaw(math.radians(30 * i))) for i in range(12)]
    depths = [renderer.render(c2w, 96, 128, 42.0).depth for c2w in poses]
    renderer.release()

    def seen(selector: FrameSelector) -> tuple[list[int], np.ndarray]:
        kept, grid = [], np.zeros(maps.frame.shape, bool)
        for i, (c2w, depth) in enumerate(zip(poses, depths)):
            if selector.keep(i, c2w, maps.carved_cells(depth, c2w, 42.0)):
                kept.append(i)
                grid[maps.carved_cells(depth, c2w, 42.0)] = True
        return kept, grid

    all_kept, all_seen = seen(FrameSelector(KeepParams("every", 1, 0.4, 50.0)))
    rule_kept, rule_seen = seen(FrameSelector(KeepParams("pose_change", 1, 0.4, 50.0)))
    novel_kept, novel_seen = seen(FrameSelector(KeepParams("pose_change", 1, 0.4, 50.0, min_new_area=0.5),
                                                maps.frame.shape, params.cell))
    assert rule_kept == [0, 2, 4, 6, 8, 10]
    assert rule_seen.sum() < 0.9 * all_seen.sum()  # the wedges between kept frames
    assert set(rule_kept) < set(novel_kept) and novel_seen.sum() >= 0.99 * all_seen.sum()
    # The novelty rule alone (no turn or move is ever enough): the spin keeps what sees new floor,
    # and the same spin again keeps nothing.
    novelty_only = FrameSelector(KeepParams("pose_change", 1, 100.0, 720.0, min_new_area=0.5), maps.frame.shape, params.cell)
    first = [i for i, (c2w, depth) in enumerate(zip(poses, depths))
             if novelty_only.keep(i, c2w, maps.carved_cells(depth, c2w, 42.0))]
    second = [i for i, (c2w, depth) in enumerate(zip(poses, depths))
              if novelty_only.keep(12 + i, c2w, maps.carved_cells(depth, c2w, 42.0))]
    assert len(first) >= 9 and second == []


def test_a_back_and_forth_loop_counts_as_stuck():
    """Two cells whose plans send the agent to each other: every move is more than 0.1 m, so the
    progress test alone never fires; the loop test does, and not again until a new window has passed."""
    explorer = FrontierExplorer.__new__(FrontierExplorer)
    explorer.trajectory, explorer._loop_from = [], 0
    a, b = np.array([5.68, 0.0, 4.41]), np.array([5.72, 0.0, 4.65])
    for step in range(LOOP_STEPS - 1):
        explorer.trajectory.append(a if (step // 7) % 2 == 0 else b)
    assert not explorer._looping(explorer.trajectory[-1])  # not a whole window yet
    explorer.trajectory.append(b)
    assert explorer._looping(b)
    explorer._loop_from = len(explorer.trajectory)  # what an abandon does
    explorer.trajectory += [a, b] * 5
    assert not explorer._looping(b)
    straight = FrontierExplorer.__new__(FrontierExplorer)
    straight.trajectory, straight._loop_from = [np.array([0.1 * i, 0.0, 0.0]) for i in range(LOOP_STEPS)], 0
    assert 0.1 * LOOP_STEPS > LOOP_RADIUS and not straight._looping(straight.trajectory[-1])


def test_the_retrace_escape_follows_the_path_back_without_its_loops():
    """An agent that came in from the north and then went back and forth between two cells (the
    trap of sweep seed 4: 600 steps between two cells beside a table, every frontier blacklisted in
    turn) retraces its way in (escape: retrace): the route leads back north to a point ESCAPE_BACK
    away, without the back-and-forth, and the first action turns towards the way it came."""
    explorer = FrontierExplorer.__new__(FrontierExplorer)
    explorer.maps = ExplorationMaps(OccupancyParams(0.05, 20.0, (0.35, 0.85), 4, 0.5, 5.0), np.zeros(3), 0.0)
    explorer.params = type("P", (), {"turn_angle": 30.0, "escape": "retrace"})()
    explorer._blocked, explorer._progress_anchor = {}, None
    way_in = [np.array([0.0, 0.0, -2.0 + 0.25 * k]) for k in range(8)]  # north to south, ends at z = -0.25
    a, b = np.array([0.0, 0.0, -0.25]), np.array([0.24, 0.0, -0.25])
    explorer.trajectory = way_in + [a, b] * 12 + [b]
    assert explorer._start_escape()
    route, steps = explorer._escape
    assert np.linalg.norm(route[-1] - b) >= ESCAPE_BACK
    assert all(np.linalg.norm(p - q) >= ROUTE_SAME for i, p in enumerate(route) for q in route[i + 1:])  # no point twice
    assert [float(p[2]) for p in route] == sorted((float(p[2]) for p in route), reverse=True)  # ever further north
    assert np.linalg.norm(route[0] - a) < 1e-9  # first back to where it turned
    # Facing south-east (away from a), the first action turns towards a; facing a, it moves.
    row, col = explorer.maps.frame.world_to_cell(b[0], b[2])
    towards_a = math.atan2(-(a[0] - b[0]), -(a[2] - b[2]))  # habitat yaw: forward is -z, yaw turns it left (+)
    assert explorer._retrace_step(towards_a, (int(row), int(col))) == "move_forward"
    assert explorer._retrace_step(towards_a + math.pi, (int(row), int(col))) in ("turn_left", "turn_right")
    assert explorer._escape[1] == steps - 2


# ----------------------------------------------------------------------------- the stage

def test_exploration_covers_the_tiny_world(tiny_exploration, tiny_world):
    stats = json.loads((tiny_exploration / "exploration_stats.json").read_text())
    assert stats["finished_reason"] == "no reachable frontier"
    coverage = json.loads((tiny_exploration / "exploration_coverage.json").read_text())
    assert coverage["coverage_navigable"] >= 0.90 and coverage["frames"] == stats["frames_kept"]
    # Plans at the agent's radius to doorway-wide frontiers bump more in the tiny world's cramped
    # rooms (21 in 257 steps, against 6 in 159 when only 30-cell frontiers got them), the price of
    # not giving up rooms behind narrowed doorways (bench/sweep_coverage.py: one 8-room floor 0.52 -> 0.999).
    assert stats["collisions"] <= 30 and stats["collisions"] <= 0.12 * stats["steps"]
    assert 0 < stats["frames_kept"] <= stats["steps"] + 1
    with ObservationReader(tiny_exploration / "observations.h5") as reader:
        assert len(reader) == stats["frames_kept"]
        assert reader.attribute("scene") == tiny_world.scene
        frame = reader[len(reader) // 2]
        assert frame.rgb.shape == (640, 480, 3) and frame.depth.dtype == np.float32
        assert 0.5 <= frame.depth.min() and frame.depth.max() <= 5.0
        grid = NavGrid.load(tiny_world.scene_paths.navgrid)
        for c2w in reader.c2w:  # every kept pose is a valid agent pose, camera 1.31 m up
            assert grid.is_navigable(c2w[:3, 3]) and c2w[1, 3] == pytest.approx(grid.floor_height + 1.31)
    assert (tiny_exploration / "exploration_map.png").stat().st_size > 10_000
    assert list((tiny_world.root / "benchmarks/explore").rglob("*.tsv"))
