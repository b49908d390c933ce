"""The synthetic world: scenes, files, navigability and episodes follow the IIN rules."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy import ndimage

from steps import config as cfg
from steps.datasets import iin
from steps.geometry import quat_to_matrix, yaw_from_quat
from steps.world.render import MeshRenderer
from steps.world.__main__ import build_scene
from steps.world.episodes import coverage
from steps.world.files import ScenePaths, load_mesh_objects, load_metadata, read_semantic_txt, write_scene
from steps.datasets.iin import GOAL_CATEGORIES
from steps.world.glb import read_glb
from steps.world.navgrid import NavGrid
from steps.world.params import episode_params


@pytest.fixture(scope="module")
def default_scene():
    config = cfg.load()
    name = cfg.scene_names(config, "val")[0]
    return config, name, *build_scene(config, "val", name, 0)


def test_default_scene_is_hm3d_like(default_scene):
    config, name, scene, grid, _ = default_scene
    low, high = config["world"]["scene"]["navigable_m2"]
    assert low <= grid.navigable_area <= high
    assert len(scene.plan.rooms) >= 3 and scene.plan.doors
    walls = [o for o in scene.objects if o.category == "wall"]
    assert max(o.aabb[1][1] for o in walls) == pytest.approx(config["world"]["scene"]["wall_height"], abs=1e-5)
    counts = {c: sum(o.category == c for o in scene.objects) for c in GOAL_CATEGORIES}
    assert sum(v > 0 for v in counts.values()) >= 4, counts
    assert max(counts.values()) >= 2, "scenes hold same-category distractors"
    assert {"table", "cabinet", "picture"} & {o.category for o in scene.objects}
    # Every room can be reached: each has navigable floor in the one connected region.
    for room in scene.plan.rooms:
        r0, c0 = grid.world_to_cell(room.x0, room.z0)
        r1, c1 = grid.world_to_cell(room.x1, room.z1)
        assert grid.navigable[r0:r1, c0:c1].any(), room


def test_scene_generation_is_deterministic(default_scene):
    config, name, scene, grid, seed = default_scene
    again, grid2, seed2 = build_scene(config, "val", name, 0)
    assert seed2 == seed
    assert [(o.object_id, o.category, o.position) for o in again.objects] == [(o.object_id, o.category, o.position) for o in scene.objects]
    assert all((a.textures[0] == b.textures[0]).all() for a, b in zip(scene.objects, again.objects))
    assert (grid.navigable == grid2.navigable).all()


def test_instances_differ_in_shape_and_texture(default_scene):
    """Instances of different models differ (exact copies, which share a model, are tested in
    tests/test_world_hardening.py)."""
    _, _, scene, _, _ = default_scene
    by_category: dict[str, dict] = {}
    for o in scene.goal_objects():
        by_category.setdefault(o.category, {}).setdefault(o.model_id, o)  # one object per model
    for models in by_category.values():
        objects = list(models.values())
        for a, b in zip(objects, objects[1:]):
            sa, sb = a.aabb[1] - a.aabb[0], b.aabb[1] - b.aabb[0]
            assert not np.allclose(np.sort(sa), np.sort(sb), atol=1e-3)
            assert not np.array_equal(a.textures[0], b.textures[0])
            assert a.textures[0].std() > 10  # rich, not flat


def test_files_round_trip(default_scene, tmp_path):
    config, name, scene, grid, seed = default_scene
    paths = ScenePaths(tmp_path, name)
    write_scene(paths, scene, grid, seed)
    objects = read_glb(paths.glb)
    assert [o.object_id for o in objects] == [o.object_id for o in scene.objects]
    for read, orig in zip(objects, scene.objects):
        assert read.category == orig.category and read.region_id == orig.region_id
        for a, b in zip(read.primitives, orig.parts):
            np.testing.assert_array_equal(a.positions, b.positions)
            np.testing.assert_array_equal(a.indices, b.indices)
        assert read.textures[0].shape == orig.textures[0].shape
        assert np.abs(read.textures[0].astype(int) - orig.textures[0].astype(int)).mean() < 6  # JPEG
    lines = paths.semantic_txt.read_text().splitlines()
    assert "HM3D Semantic Annotations" in lines[0]
    assert all(re.fullmatch(r'\d+,[0-9A-F]{6},"[^"]+",\d+', line) for line in lines[1:])
    semantic = read_semantic_txt(paths.semantic_txt)
    assert sorted(semantic) == sorted(o.object_id for o in scene.objects)
    loaded = NavGrid.load(paths.navgrid)
    assert (loaded.navigable == grid.navigable).all() and loaded.cell == grid.cell
    assert load_metadata(paths.scene_json)["scene_id"] == name
    assert not list(tmp_path.glob("*.tmp*"))
    import trimesh  # a test extra (make setup installs it)

    loaded_scene = trimesh.load(paths.glb, force="scene")
    # A standard glTF reader sees the same triangles.
    assert sum(len(g.faces) for g in loaded_scene.dump()) == sum(p.triangle_count for o in scene.objects for p in o.parts)


def test_corrupt_files_give_clear_errors(default_scene, tmp_path):
    config, name, scene, grid, seed = default_scene
    paths = ScenePaths(tmp_path, name)
    write_scene(paths, scene, grid, seed)
    data = paths.glb.read_bytes()
    paths.glb.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=rf"{name}.glb: truncated"):
        read_glb(paths.glb)
    paths.navgrid.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=rf"{name}.navgrid.npz"):
        NavGrid.load(paths.navgrid)
    paths.semantic_txt.write_text("HM3D Semantic Annotations\n12,FFFFFF,chair\n")
    with pytest.raises(ValueError, match=r"semantic.txt:2"):
        read_semantic_txt(paths.semantic_txt)


def test_navigability_keeps_the_agent_radius_clear(default_scene):
    _, _, _, grid, _ = default_scene
    clearance = ndimage.distance_transform_edt(~grid.obstacles) * grid.cell
    assert clearance[grid.navigable].min() >= grid.agent_radius - 1e-9
    labels, count = ndimage.label(grid.navigable)
    assert count == 1


def test_geodesics(default_scene):
    _, _, _, grid, _ = default_scene
    rng = np.random.default_rng(0)
    points = grid.navigable_points()
    a, b = points[rng.choice(len(points), 2, replace=False)]
    field = grid.distance_field(a[None])
    assert grid.lookup(field, a) == 0.0
    d_ab = grid.lookup(field, b)
    euclid = float(np.linalg.norm(a - b))
    assert euclid - grid.cell <= d_ab < 5 * euclid + 10
    assert grid.geodesic_distance(b, a[None]) == pytest.approx(d_ab, abs=3 * grid.cell)
    assert np.isinf(field[~grid.navigable]).all()


def test_episodes_follow_the_iin_rules(tiny_world):
    params = episode_params(tiny_world.config)
    content = iin.read_scene_episodes(tiny_world.episodes_root / tiny_world.split / "content" / f"{tiny_world.scene}.json.gz")
    grid = NavGrid.load(tiny_world.scene_paths.navgrid)
    metadata = {o["object_id"]: o for o in load_metadata(tiny_world.scene_paths.scene_json)["objects"]}
    renderer = MeshRenderer(load_mesh_objects(tiny_world.scene_paths.glb))
    assert content.goals and len(content.episodes) == tiny_world.config["world"]["splits"]["val"]["episodes_per_scene"]
    for key, goal in content.goals.items():
        obj = metadata[goal.object_id]
        assert key == f"{tiny_world.scene}_{goal.object_id}" and goal.object_category == obj["category"] in GOAL_CATEGORIES
        assert goal.object_name == f"{obj['label']}_{goal.object_id}"
        np.testing.assert_allclose(goal.position, (np.array(obj["aabb_min"]) + np.array(obj["aabb_max"])) / 2)
        ious = [v.iou for v in goal.view_points]
        assert ious == sorted(ious, reverse=True)
        lo, hi = np.array(obj["aabb_min"]), np.array(obj["aabb_max"])
        for vp in goal.view_points:
            p = np.array(vp.position)
            assert grid.is_navigable(p)
            assert np.allclose(np.round(p[[0, 2]] / params.view_point_spacing) * params.view_point_spacing, p[[0, 2]], atol=1e-6)
            gap = np.maximum(np.maximum(lo - p, 0), p - hi)[[0, 2]]
            assert np.hypot(*gap) <= params.view_point_radius + 1e-6
            forward = quat_to_matrix(vp.rotation) @ np.array([0, 0, -1.0])
            to_object = (goal.position - p)[[0, 2]]
            assert forward[[0, 2]] @ to_object / np.linalg.norm(to_object) > 0.999
        for ig in goal.image_goals:
            assert ig.image_dimensions == [512, 512] and isinstance(ig.hfov, int)
            assert params.hfov_range[0] <= ig.hfov <= params.hfov_range[1]
            height = ig.position[1] - grid.floor_height
            assert params.camera_height_range[0] <= height <= params.camera_height_range[1]
            # The camera distance is drawn in the floor plane, on the configured radii.
            horizontal = np.hypot(*(np.array(ig.position) - goal.position)[[0, 2]])
            assert params.camera_distance_range[0] - 1e-6 <= horizontal <= params.camera_distance_range[1] + 1e-6
            assert params.min_object_coverage < ig.object_coverage <= params.max_object_coverage
            assert ig.frame_coverage > params.frame_coverage_base + params.frame_coverage_slope * goal.object_surface_area
            frame_cov, object_cov, rgb = coverage(renderer, ig, goal.object_id)
            assert (frame_cov, object_cov) == pytest.approx((ig.frame_coverage, ig.object_coverage), abs=1e-9)
            assert rgb.shape == (512, 512, 3)
            # Jitter: the camera looks within the aim offset (a share of the half FOV) plus the
            # configured yaw of the object centre.
            forward = quat_to_matrix(ig.rotation) @ np.array([0, 0, -1.0])
            to_object = goal.position - np.array(ig.position)
            yaw_error = math.degrees(abs(math.atan2(forward[0], forward[2]) - math.atan2(to_object[0], to_object[2])))
            bound = params.look_at_jitter * ig.hfov / 2 + params.yaw_jitter_deg
            assert min(yaw_error, 360 - yaw_error) <= bound + 1e-6
    for episode in content.episodes:
        start = np.array(episode.start_position)
        assert grid.is_navigable(start)
        assert np.linalg.norm(episode.start_rotation) == pytest.approx(1.0)
        assert -math.pi <= yaw_from_quat(episode.start_rotation) <= math.pi
        assert episode.start_rotation[0] == 0 and episode.start_rotation[2] == 0
        points = np.array([v.position for v in episode.goal.view_points])
        geodesic = grid.geodesic_distance(start, points)
        assert geodesic == pytest.approx(episode.geodesic_distance, abs=1e-6)
        assert params.geodesic_range[0] <= geodesic <= params.geodesic_range[1]
        assert geodesic >= params.min_geodesic_ratio * episode.euclidean_distance
        assert episode.euclidean_distance == pytest.approx(np.linalg.norm(points - start, axis=1).min())
    renderer.release()


def test_world_figures_exist(tiny_world):
    import cv2

    for suffix in ("topdown", "goals"):
        image = cv2.imread(str(tiny_world.figures / f"{tiny_world.scene}.{suffix}.png"))
        assert image is not None and image.shape[0] > 100 and image.std() > 5
