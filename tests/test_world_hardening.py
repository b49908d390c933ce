"""Issue 17's world: exact copies, all six goal categories on every floor, dining sets that say
why they are short, goal cameras sampled as habitat's generator samples them, and the world
statistics (ours and the real IIN val_mini, by one code)."""

from __future__ import annotations

import copy
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from steps import config as cfg
from steps.datasets.iin import GOAL_CATEGORIES, Goal, ImageGoal, ViewPoint, read_scene_episodes
from steps.geometry import look_at_rotation, matrix_to_quat, quat_to_matrix
from steps.world.__main__ import build_scene, main as world_main
from steps.world.episodes import MAX_PITCH_DEG, _visible_fraction, coverage, make_episodes, camera_radii
from steps.world.files import ScenePaths, goal_objects, load_mesh_objects, load_metadata, write_scene
from steps.world.navgrid import NavGrid
from steps.world.params import episode_params, scene_params
from steps.world.render import MeshRenderer
from steps.world.scene import generate_scene
from steps.world.stats import DatasetSpec, copy_groups, dataset_row
from tests.conftest import FIXTURE_DATASET





def _config(**scene) -> dict:
    config = copy.deepcopy(cfg.load())
    config["world"]["scene"].update(scene)
    return config


def _local_positions(obj) -> list[np.ndarray]:
    """The object's vertices in its own frame (placement translation and yaw undone)."""
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return [(p.positions.astype(np.float64) - np.asarray(obj.position)) @ rot for p in obj.parts]


# Floors drawn by the test of category presence, as the world stage draws them (build_scene,
# which redraws a floor lacking a category): the default floors, larger ones (5-8 rooms,
# 110-190 m^2, navigable 50-200 m^2) and the tiny test world's (2-3 rooms, ~35 m^2).
FLOORS = {
    "default": ({}, range(10)),
    "large": ({"rooms": [5, 8], "area_m2": [110.0, 190.0], "navigable_m2": [50.0, 200.0]}, range(5)),
    "tiny": ({"rooms": [2, 3], "area_m2": [30.0, 38.0], "navigable_m2": [8.0, 40.0]}, range(5)),
}


@pytest.fixture(scope="module")
def many_scenes():
    scenes = []
    for label, (overrides, indices) in FLOORS.items():
        config = _config(**overrides)
        scenes += [(label, index, build_scene(config, "hardening", f"{label}{index}", index)[0]) for index in indices]
    return scenes


@pytest.fixture(scope="module")
def default_scene():
    config = cfg.load()
    name = cfg.scene_names(config, "val")[0]
    return config, name, *build_scene(config, "val", name, 0)


def test_every_floor_holds_all_six_goal_categories(many_scenes):
    for label, seed, scene in many_scenes:
        present = {o.category for o in scene.objects}
        assert set(GOAL_CATEGORIES) <= present, (label, seed, scene.stats["key_pieces"], scene.stats["fallbacks"])
        assert scene.stats["missing_categories"] == []
        # Every key piece was placed (or the fallback put its category in another room).
        for piece in scene.stats["key_pieces"]:
            assert piece["object_id"] is not None or piece["category"] in scene.categories(), (label, seed, piece)
    # The first draw nearly always holds them: redraws are the exception.
    redrawn = sum(any("lacks" in r["why"] for r in scene.stats["rejected_draws"]) for _, _, scene in many_scenes)
    assert redrawn <= len(many_scenes) // 6, redrawn


def test_dining_sets_get_their_chairs_or_say_why(many_scenes):
    sets = 0
    for label, seed, scene in many_scenes:
        for record in scene.stats["dining_sets"]:
            sets += 1
            assert record["chairs_placed"] == record["chairs_requested"] or record["why_short"], (label, seed, record)
            if record["chairs_placed"]:
                # The set's chairs are one model, standing in the set's room.
                chairs = [o for o in scene.objects if o.category == "chair" and o.region_id == record["room"]]
                per_model = {}
                for o in chairs:
                    per_model[o.model_id] = per_model.get(o.model_id, 0) + 1
                assert max(per_model.values()) >= record["chairs_placed"], (label, seed, record, per_model)
    assert sets >= 8
    asked = [(r["chairs_placed"], r["chairs_requested"]) for _, _, s in many_scenes for r in s.stats["dining_sets"]]
    assert sum(p == q for p, q in asked) >= 0.7 * len(asked), asked


def test_copies_share_mesh_and_texture(default_scene, tmp_path):
    config, name, scene, grid, seed = default_scene
    groups: dict[int, list] = {}
    for o in scene.objects:
        if o.model_id:
            groups.setdefault(o.model_id, []).append(o)
    copied = [g for g in groups.values() if len(g) > 1]
    assert copied and scene.stats["copies"] == sum(len(g) - 1 for g in copied)
    assert any(g[0].category == "chair" and len(g) >= 4 for g in copied), "a dining set's chairs are one model"
    for members in copied:
        first = members[0]
        for other in members[1:]:
            assert other.category == first.category and other.raw_label == first.raw_label
            assert other.textures is first.textures  # the same images, not look-alikes
            for a, b in zip(_local_positions(first), _local_positions(other)):
                np.testing.assert_allclose(a, b, atol=2e-4)
            for pa, pb in zip(first.parts, other.parts):
                np.testing.assert_array_equal(pa.indices, pb.indices)
    # Different models of a category differ.
    for category in GOAL_CATEGORIES:
        models = {o.model_id: o for o in scene.objects if o.category == category}
        firsts = list(models.values())
        for a, b in zip(firsts, firsts[1:]):
            assert not np.array_equal(a.textures[0], b.textures[0]), category
    # The written files show the same copies: a reader that knows nothing of model ids finds them.
    paths = ScenePaths(tmp_path, name)
    write_scene(paths, scene, grid, seed)
    found = {frozenset(ids) for ids in copy_groups(paths.glb)}
    expected = {frozenset(o.object_id for o in g) for g in copied if g[0].category in GOAL_CATEGORIES}
    assert found == expected


def test_copy_share_sets_how_many_pieces_are_copies():
    counts = {}
    for share in (0.0, 1.0):
        params = dataclasses.replace(scene_params(cfg.load()), copy_share=share)
        counts[share] = sum(generate_scene("c", seed, params).stats["copies"] for seed in (3, 4))
    assert 0 < counts[0.0] < counts[1.0], counts  # sets are copies even with no share of loose copies


def test_build_scene_redraws_floors_that_lack_a_category():
    # One-room floors have no bathroom (so no toilet): those draws are rejected and redrawn.
    config = _config(rooms=[1, 2], area_m2=[22.0, 30.0], navigable_m2=[5.0, 40.0])
    rejected = 0
    for index in range(4):
        scene, _, _ = build_scene(config, "val", f"r{index}", index)
        assert set(GOAL_CATEGORIES) <= scene.categories()
        rejected += sum("lacks toilet" in r["why"] for r in scene.stats["rejected_draws"])
    assert rejected >= 1
    with pytest.raises(ValueError, match="six goal categories"):
        build_scene(_config(rooms=[1, 1], area_m2=[22.0, 30.0], navigable_m2=[5.0, 40.0]), "val", "x", 0)


def test_goal_cameras_are_sampled_as_habitats_generator_does(tiny_world):
    params = episode_params(tiny_world.config)
    content = read_scene_episodes(tiny_world.episodes_root / tiny_world.split / "content" / f"{tiny_world.scene}.json.gz")
    radii = camera_radii(params)
    assert radii is not None and np.allclose(radii, [0.5, 1.0, 1.5, 2.0])
    seen_radii = set()
    counts = [len(goal.image_goals) for goal in content.goals.values()]
    assert min(counts) >= 1 and max(counts) == params.image_goals_per_object  # the quota is filled where views allow
    for goal in content.goals.values():
        for ig in goal.image_goals:
            offset = np.array(ig.position) - np.array(goal.position)
            horizontal = float(np.hypot(offset[0], offset[2]))
            assert np.min(np.abs(radii - horizontal)) < 1e-4, horizontal  # in the floor plane, on habitat's radii
            seen_radii.add(round(horizontal, 1))
            rot = quat_to_matrix(ig.rotation)
            assert abs(rot[1, 0]) < 1e-6  # no roll: the camera's x axis stays level
            pitch = math.degrees(math.asin(-rot[1, 2]))
            assert abs(pitch) <= MAX_PITCH_DEG + 1e-6
            assert params.min_object_coverage < ig.object_coverage <= params.max_object_coverage
    assert len(seen_radii) >= 2


def test_culled_renders_give_the_same_coverage(tiny_world):
    """objects_between (the fast path) against rendering the whole scene (the reference)."""
    paths = tiny_world.scene_paths
    renderer = MeshRenderer(load_mesh_objects(paths.glb))
    grid = NavGrid.load(paths.navgrid)
    objects = goal_objects(load_metadata(paths.scene_json), GOAL_CATEGORIES)
    rng = np.random.default_rng(5)
    points = grid.navigable_points()
    culled_any = False
    for k in range(40):
        obj = objects[k % len(objects)]
        eye = points[int(rng.integers(len(points)))] + np.array([0.0, rng.uniform(0.8, 1.5), 0.0])
        target = obj.centre + rng.uniform(-0.3, 0.3, 3)
        goal = ImageGoal([float(v) for v in eye], [float(v) for v in matrix_to_quat(look_at_rotation(eye, target))],
                         0.0, 0.0, int(rng.integers(60, 121)), [96, 96])
        occluders = renderer.objects_between(eye, obj.aabb_min, obj.aabb_max)
        culled_any |= len(occluders) < len(renderer._draws)
        assert coverage(renderer, goal, obj.object_id, occluders)[:2] == coverage(renderer, goal, obj.object_id)[:2]
        c2w = np.eye(4)
        c2w[:3, :3], c2w[:3, 3] = quat_to_matrix(goal.rotation), eye
        assert _visible_fraction(renderer, c2w, 48, 64, 42.0, obj.object_id, occluders) == \
            _visible_fraction(renderer, c2w, 48, 64, 42.0, obj.object_id)
    renderer.release()
    assert culled_any


def _open_grid(size_m: float = 6.0, cell: float = 0.05) -> NavGrid:
    n = int(size_m / cell)
    navigable = np.ones((n, n), bool)
    navigable[[0, -1], :] = navigable[:, [0, -1]] = False
    return NavGrid(navigable, -size_m / 2, -size_m / 2, cell, 0.0, 0.17)


def test_goal_draw_follows_instances_or_categories():
    grid = _open_grid()
    image = ImageGoal([0.0, 1.2, 0.0], [0.0, 0.0, 0.0, 1.0], 0.1, 0.8, 90, [512, 512])
    goals = {}
    for k, (category, x) in enumerate([("chair", -2.0), ("chair", -1.0), ("chair", 0.0), ("chair", 1.0), ("chair", 2.0),
                                       ("bed", 2.0)]):
        z = 2.0 if category == "bed" else -2.0
        view = ViewPoint([x, 0.0, z + 0.5], [0.0, 0.0, 0.0, 1.0], 1.0)
        goals[f"S_{k + 1}"] = Goal([x, 0.5, z], k + 1, f"{category}_{k + 1}", category, 1.0, [view], [image])
    base = episode_params(cfg.load())
    share = {}
    for draw in ("instance", "category"):
        params = dataclasses.replace(base, goal_draw=draw, geodesic_range=(0.5, 30.0), min_geodesic_ratio=1.0)
        episodes = make_episodes(np.random.default_rng(0), "d/S/S.glb", "", goals, grid, 300, params)
        assert len(episodes) == 300
        share[draw] = sum(e.object_category == "bed" for e in episodes) / 300
    assert share["instance"] < 0.3 < 0.4 < share["category"], share  # 1/6 against 1/2
    with pytest.raises(ValueError, match="goal_draw"):
        dataclasses.replace(base, goal_draw="room")


def test_world_stats_of_the_real_fixture_and_ours(tiny_world, tmp_path):
    real = dataset_row(DatasetSpec("real", FIXTURE_DATASET, "val_mini", None))
    assert (real["scenes"], real["episodes"], real["goals"]) == (2, 48, 38)
    assert real["chairs_per_scene"] == "9 7" and real["goals_per_scene"] == "20 18"
    assert real["distractors_per_episode_mean"] == pytest.approx(182 / 48)
    assert real["single_instance_episodes"] == 5 and real["scenes_missing_a_category"] == 0
    assert real["image_goals_per_goal_median"] == 11.0
    assert 0.77 < real["object_coverage_median"] < 0.79
    assert real["camera_floor_distance_min"] == pytest.approx(0.5, abs=1e-4)
    assert real["camera_floor_distance_max"] == pytest.approx(2.0, abs=1e-4)
    assert "annotated_objects_per_scene" not in real
    scenes_root = tiny_world.root / "results/world/scene_datasets" / tiny_world.config["world"]["scene_dataset"]
    ours = dataset_row(DatasetSpec("tiny", tiny_world.episodes_root, tiny_world.split, scenes_root))
    metadata = load_metadata(tiny_world.scene_paths.scene_json)
    assert ours["annotated_objects_per_scene"] == str(len(metadata["objects"]))
    assert ours["scenes_missing_a_category"] == 0
    # The CLI writes both tables (atomically), or exits 2 naming the bad argument.
    csv_path, md_path = tmp_path / "tables/world_stats.csv", tmp_path / "tables/world_stats.md"
    rows = [f"real val_mini={FIXTURE_DATASET}:val_mini", f"tiny={tiny_world.episodes_root}:{tiny_world.split}:{scenes_root}"]
    assert world_main(["stats", *[a for r in rows for a in ("--row", r)], "--csv", str(csv_path), "--markdown", str(md_path)]) == 0
    lines = csv_path.read_text().splitlines()
    assert lines[0].startswith("dataset,scenes,episodes,goals,") and len(lines) == 3
    assert "real val_mini" in md_path.read_text() and "Targets" in md_path.read_text()
    assert not list(csv_path.parent.glob("*.tmp*"))
    assert world_main(["stats", "--row", "no-equals-sign", "--csv", str(csv_path)]) == 2
    assert world_main(["stats", "--row", f"x={tmp_path}:nosplit", "--csv", str(csv_path)]) == 2
