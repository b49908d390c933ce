"""Goal-camera localization (steps/matching/localize.py) on a synthetic map with the real rasterizer.

The map: a textured back wall and floor and two identical copies of a box "chair" 2 m apart, so
that only the goal camera's pose tells the copies apart. Correspondences are exact (render pixels
lifted with the rendered depth and projected into the goal camera) plus noise and outliers: the
matcher's job is tested elsewhere (tests/test_matching.py).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from steps.geometry import c2w_habitat_to_w2c_opencv, intrinsics, look_at_rotation
from steps.matching.localize import (
    GoalLocalizer,
    centre_weights,
    colour_agreement,
    SETTINGS,
    lift_render_points,
    reaching_view,
    solve_goal_pose,
)
from steps.matching.params import LocalizeParams
from steps.matching.selection import rank_by_visibility, weigh_by_prior
from steps.raster import Camera, rasterize
from steps.renders.render import MEMBER_LOGIT, MapTensors, render_poses

PARAMS = LocalizeParams(enabled=True, min_inliers=12, reprojection_px=2.0, max_iters=1000, confidence=0.999,
                        resolution=64, agreement_blocks=1, centre_sigma=0.3, min_visible=1.0, prior_power=0.0,
                        min_object_coverage=0.0, min_frame_coverage=0.0)  # no fit test; FIT below has one
CHAIRS = (np.array([-1.0, 0.45, -2.5]), np.array([1.0, 0.45, -2.5]))
HFOV = 70.0


def grid(a: np.ndarray, b: np.ndarray, c: np.ndarray, step: float) -> np.ndarray:
    """Points a + s (b - a) + t (c - a) on a parallelogram, ``step`` metres apart: [M, 3]."""
    ns, nt = int(np.linalg.norm(b - a) / step) + 1, int(np.linalg.norm(c - a) / step) + 1
    s, t = np.meshgrid(np.linspace(0, 1, ns), np.linspace(0, 1, nt), indexing="ij")
    return (a + s.reshape(-1, 1) * (b - a) + t.reshape(-1, 1) * (c - a)).astype(np.float32)


@pytest.fixture(scope="module")
def scene():
    """(MapTensors, members of the two copies) of the synthetic room."""
    rng = np.random.default_rng(0)
    wall = grid(np.array([-3.0, 0.0, -4.0]), np.array([3.0, 0.0, -4.0]), np.array([-3.0, 2.5, -4.0]), 0.04)
    floor = grid(np.array([-3.0, 0.0, -4.0]), np.array([3.0, 0.0, -4.0]), np.array([-3.0, 0.0, 1.5]), 0.04)
    chair = grid(np.array([-0.25, -0.45, 0.0]), np.array([0.25, -0.45, 0.0]), np.array([-0.25, 0.45, 0.0]), 0.03)
    chair_colours = rng.uniform(0, 1, (len(chair), 3))  # one texture, two copies
    room = np.concatenate([wall, floor])
    room_colours = rng.uniform(0, 1, (len(room), 3))
    means = np.concatenate([room, chair + CHAIRS[0], chair + CHAIRS[1]])
    colours = np.concatenate([room_colours, chair_colours, chair_colours])
    n = len(means)
    tensors = MapTensors(torch.tensor(means, dtype=torch.float32),
                         torch.full((n,), float(np.log(0.03)), dtype=torch.float32),
                         torch.full((n,), 4.0, dtype=torch.float32), torch.tensor(colours, dtype=torch.float32))
    first = len(room)
    members = {0: np.arange(first, first + len(chair)), 1: np.arange(first + len(chair), n)}
    return tensors, members


def camera_at(eye, target) -> np.ndarray:
    """Habitat c2w [4, 4] at ``eye`` looking at ``target``."""
    c2w = np.eye(4)
    c2w[:3, :3] = look_at_rotation(np.asarray(eye, float), np.asarray(target, float))
    c2w[:3, 3] = eye
    return c2w


def project(w2c: np.ndarray, k: np.ndarray, world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(pixels [M, 2], depth [M]) of world points in an OpenCV camera."""
    cam = world @ w2c[:3, :3].T + w2c[:3, 3]
    return (cam @ k.T)[:, :2] / cam[:, 2:3], cam[:, 2]


def correspondences(scene, render_c2w, goal_c2w, goal_size, rng, outliers=0.3):
    """Exact render -> goal correspondences with 0.3 px noise and a share of random outliers:
    (render depth, render K, world points, goal pixels)."""
    tensors, _ = scene
    w, h = 160, 120
    k_render = intrinsics(w, h, HFOV)
    depth = render_poses(tensors, None, [render_c2w], k_render, w, h).depth[0]
    ys, xs = np.nonzero(depth > 0)
    pick = rng.choice(len(xs), 400, replace=False)
    points = np.stack([xs[pick], ys[pick]], 1).astype(np.float64) + 0.5  # render pixel centres
    world, valid = lift_render_points(points, (w, h), depth, k_render, render_c2w)
    assert valid.all()
    k_goal = intrinsics(goal_size, goal_size, HFOV)
    goal_depth = render_poses(tensors, None, [goal_c2w], k_goal, goal_size, goal_size).depth[0]
    pixels, z = project(c2w_habitat_to_w2c_opencv(goal_c2w), k_goal, world)
    inside = (z > 0) & (pixels >= 0).all(1) & (pixels < goal_size).all(1)
    col = np.clip(pixels[:, 0].astype(int), 0, goal_size - 1)
    row = np.clip(pixels[:, 1].astype(int), 0, goal_size - 1)
    seen = inside & (np.abs(goal_depth[row, col] - z) < 0.1)  # not occluded in the goal view
    world, pixels = world[seen], pixels[seen] + rng.normal(0, 0.3, (int(seen.sum()), 2))
    bad = rng.random(len(world)) < outliers
    pixels[bad] = rng.uniform(0, goal_size, (int(bad.sum()), 2))
    return depth, k_render, world, pixels


def test_lifted_render_points_reproject_to_their_pixels(scene):
    tensors, _ = scene
    c2w = camera_at([0.3, 1.2, 1.0], [0.0, 0.8, -3.0])
    w, h = 160, 120
    k = intrinsics(w, h, HFOV)
    depth = render_poses(tensors, None, [c2w], k, w, h).depth[0]
    points = np.array([[40.5, 50.5], [80.5, 60.5], [120.5, 100.5]])  # pixel centres (wall, floor)
    world, valid = lift_render_points(points * 2.0, (2 * w, 2 * h), depth, k, c2w)  # a feature image at 2x
    assert valid.all()
    pixels, z = project(c2w_habitat_to_w2c_opencv(c2w), k, world)
    np.testing.assert_allclose(pixels, points, atol=1e-6)
    np.testing.assert_allclose(z, depth[points[:, 1].astype(int), points[:, 0].astype(int)], atol=1e-5)
    assert (world[:, 2] < 1.0).all()  # in front of the camera (habitat: -z)
    _, valid = lift_render_points(np.array([[0.0, 0.0]]), (w, h), np.zeros((h, w), np.float32), k, c2w)
    assert not valid.any()  # no depth, no point


def test_pnp_recovers_the_goal_camera_despite_outliers(scene):
    rng = np.random.default_rng(1)
    goal = camera_at([0.9, 1.1, -0.9], CHAIRS[1])
    _, _, world, pixels = correspondences(scene, camera_at([0.0, 1.2, 1.0], [0.0, 0.8, -3.0]), goal, 128, rng)
    pose = solve_goal_pose(world, pixels, intrinsics(128, 128, HFOV), PARAMS, seed=0)
    assert pose is not None and pose.inliers >= 0.5 * len(world)
    np.testing.assert_allclose(pose.position, goal[:3, 3], atol=0.03)
    np.testing.assert_allclose(pose.w2c, c2w_habitat_to_w2c_opencv(goal), atol=0.02)
    again = solve_goal_pose(world, pixels, intrinsics(128, 128, HFOV), PARAMS, seed=0)
    np.testing.assert_array_equal(again.w2c, pose.w2c)  # seeded
    assert solve_goal_pose(world[:5], pixels[:5], intrinsics(128, 128, HFOV), PARAMS, seed=0) is None


@pytest.mark.parametrize("goal_chair", [0, 1])
def test_the_localized_view_tells_identical_copies_apart(scene, goal_chair):
    """Both copies are candidates and look the same; the goal camera aims at one. A second,
    self-consistent but wrong correspondence set (the goal points shifted 1 m sideways, as a
    repeated wall texture gives) has more points, so it wins the pooled RANSAC: the colour
    agreement with the goal image must still pick the right pose."""
    tensors, members = scene
    rng = np.random.default_rng(2 + goal_chair)
    size = 128
    goal = camera_at(CHAIRS[goal_chair] + np.array([0.2, 0.65, 1.3]), CHAIRS[goal_chair])
    render = camera_at([0.0, 1.2, 1.0], [0.0, 0.8, -3.0])
    depth, k_render, world, pixels = correspondences(scene, render, goal, size, rng, outliers=0.2)
    shifted_world = np.concatenate([world, world]) + np.array([1.0, 0.0, 0.0])
    shifted_pixels = np.concatenate([pixels, pixels]) + rng.normal(0, 0.3, (2 * len(pixels), 2))
    localizer = GoalLocalizer(PARAMS, tensors, members, np.stack([depth, depth]), np.stack([render, render]),
                              k_render, seed=0)
    k_goal = intrinsics(size, size, HFOV)
    goal_small = render_poses(tensors, None, [goal], intrinsics(64, 64, HFOV), 64, 64).rgb[0].astype(np.float32) / 255
    found = localizer.localize(goal_small, k_goal, size, [(0, world, pixels), (1, shifted_world, shifted_pixels)], [0, 1])
    assert found is not None and found.hypotheses == 3  # pooled, and one per render
    np.testing.assert_allclose(found.pose.position, goal[:3, 3], atol=0.05)
    assert found.pose.source == 0 and found.agreement > 0.9
    other = 1 - goal_chair
    assert found.visibility[goal_chair] > 5 * max(found.visibility[other], 1.0)
    assert rank_by_visibility(found.visibility, PARAMS.min_visible)[0] == goal_chair
    assert localizer.localize(goal_small, k_goal, size, [], [0, 1]) is None  # nothing to localize with


@pytest.mark.parametrize("eye, target", [([0.3, 1.2, 1.0], [0.0, 0.8, -3.0]),  # the room, most of it in view
                                         ([2.5, 1.0, -3.0], [2.9, 0.3, -3.9]),  # a corner: most of it out of view
                                         ([-1.0, 0.9, -1.2], CHAIRS[0])])  # close to one chair
def test_the_view_renders_only_what_reaches_it_and_equals_the_whole_map(scene, eye, target):
    """GoalLocalizer.view rasterizes the Gaussians of reaching_view only; the colour and the
    candidates' channels must equal those of the whole map with one-hot member logits."""
    tensors, members = scene
    localizer = GoalLocalizer(PARAMS, tensors, members, np.zeros((1, 4, 4), np.float32), np.eye(4)[None],
                              np.eye(3), seed=0)
    s = PARAMS.resolution
    w2c = c2w_habitat_to_w2c_opencv(camera_at(eye, target))
    k = intrinsics(s, s, HFOV)
    colour, weight = localizer.view(w2c, k, s, [0, 1])
    n = len(tensors)
    logits = torch.full((n, 3), -MEMBER_LOGIT)
    logits[:, -1] = MEMBER_LOGIT
    for channel in (0, 1):
        logits[members[channel], -1] = -MEMBER_LOGIT
        logits[members[channel], channel] = MEMBER_LOGIT
    whole = rasterize(tensors.means, tensors.log_radii, tensors.logit_opacities, tensors.colours,
                      Camera(torch.tensor(k, dtype=torch.float32), torch.tensor(w2c, dtype=torch.float32), s, s),
                      logits, settings=dataclasses.replace(SETTINGS, with_stats=True))
    np.testing.assert_allclose(colour, whole.colour.clamp(0, 1).numpy(), atol=1e-6)
    np.testing.assert_allclose(weight, whole.semantics[..., :-1].numpy(), atol=1e-6)
    index = reaching_view(tensors, w2c, k, s, s).numpy()
    assert (np.diff(index) > 0).all()  # ascending: the map's order
    drawn = np.nonzero(whole.stats.radii2d.numpy() > 0)[0]  # what the rasterizer kept of the whole map
    assert len(drawn) > 0 and np.isin(drawn, index).all()
    assert len(index) < 0.9 * n  # the room behind or beside the camera is left out


def test_centre_weights_and_agreement():
    w = centre_weights(8, 0.3)
    assert w.shape == (8, 8) and np.isclose(w.max(), w[3:5, 3:5].max()) and w[0, 0] < w[3, 3]
    np.testing.assert_allclose(w, w.T)
    a = np.random.default_rng(0).uniform(0, 1, (8, 8, 3)).astype(np.float32)
    assert colour_agreement(a, a) == pytest.approx(1.0)
    assert colour_agreement(a, 1 - a) == pytest.approx(-1.0)
    assert colour_agreement(np.zeros_like(a), a) == 0.0


def test_block_agreement_is_the_mean_ncc_of_the_tiles():
    rng = np.random.default_rng(1)
    a, b = rng.uniform(0, 1, (2, 12, 12, 3)).astype(np.float32)
    tiles = [colour_agreement(a[i:i + 4, j:j + 4], b[i:i + 4, j:j + 4]) for i in (0, 4, 8) for j in (0, 4, 8)]
    assert colour_agreement(a, b, 3) == pytest.approx(np.mean(tiles))
    assert colour_agreement(a, a, 3) == pytest.approx(1.0)
    # one large bright patch dominates the whole-image NCC, not the tiles': a render that shares only
    # the patch agrees well as a whole, while one that shares the structure everywhere else wins by tiles
    goal = rng.uniform(0.3, 0.5, (12, 12, 3)).astype(np.float32)
    goal[:6, :6] = 1.0
    patch_only = np.full_like(goal, 0.4)
    patch_only[:6, :6] = 1.0
    structure = goal.copy()
    structure[:6, :6] = 0.4
    assert colour_agreement(patch_only, goal) > colour_agreement(structure, goal)
    assert colour_agreement(structure, goal, 2) > colour_agreement(patch_only, goal, 2)


def test_rank_by_visibility_keeps_the_visible_most_first():
    assert rank_by_visibility({3: 5.0, 1: 5.0, 2: 9.0, 7: 0.5}, 1.0) == [2, 1, 3]
    assert rank_by_visibility({3: 0.5}, 1.0) == []


def test_the_classifier_prior_reweighs_the_visible_candidates():
    """localize.prior_power: visibility x p(category)^power; a strong enough prior turns the
    ranking, power 0 or no prior leaves it as it is."""
    visibility = {0: 400.0, 1: 100.0}
    prior = {0: 0.1, 1: 0.8}
    assert weigh_by_prior(visibility, prior, 0.0) == visibility
    assert weigh_by_prior(visibility, {}, 2.0) == visibility
    assert weigh_by_prior(visibility, prior, 1.0) == pytest.approx({0: 40.0, 1: 80.0})
    assert rank_by_visibility(weigh_by_prior(visibility, prior, 0.5), 1.0) == [0, 1]  # 126 vs 89
    assert rank_by_visibility(weigh_by_prior(visibility, prior, 1.0), 1.0) == [1, 0]


FIT = dataclasses.replace(PARAMS, min_object_coverage=0.6, min_frame_coverage=0.01)


def test_coverage_is_the_shown_share_of_the_projection(scene):
    """A copy wholly in view shows nearly all of its projection (the floor's Gaussians hide a little
    of its foot); one centred on the frame's edge about half; the estimate is the visible member
    weight over the members rendered alone on a wider image plane."""
    tensors, members = scene
    localizer = GoalLocalizer(FIT, tensors, members, np.zeros((1, 8, 8)), np.eye(4)[None], np.eye(3), seed=0)
    size = 128
    k = intrinsics(size, size, HFOV)
    whole = c2w_habitat_to_w2c_opencv(camera_at(CHAIRS[0] + np.array([0.0, 0.4, 2.0]), CHAIRS[0]))
    _, _, pixels = localizer.render(whole, k, size, [0, 1])
    assert 0.85 < localizer.coverage(whole, k, size, 0, float(pixels[0])) <= 1.0
    aim = CHAIRS[0] + np.array([0.0, 0.0, 2.0]) + np.array([np.tan(np.radians(HFOV / 2)) * 2.0, 0.4, -2.0])
    edge = c2w_habitat_to_w2c_opencv(camera_at(CHAIRS[0] + np.array([0.0, 0.4, 2.0]), aim))  # chair centre on the left edge
    _, _, pixels = localizer.render(edge, k, size, [0, 1])
    assert 0.35 < localizer.coverage(edge, k, size, 0, float(pixels[0])) < 0.65
    assert localizer.coverage(edge, k, size, 0, 0.0) == 0.0


def test_the_fit_test_picks_the_candidate_framed_like_a_goal_image(scene):
    """From close beside one copy, the view holds a sliver of it near the centre (most of it is out
    of frame) and the other copy whole further off. The most visible copy does not fit a goal
    image, the other does, and the selection may pick only the fitting one."""
    tensors, members = scene
    rng = np.random.default_rng(7)
    size = 128
    goal = camera_at(np.array([-0.8, 0.6, -1.8]), np.array([-0.3, 0.45, -2.5]))
    render = camera_at([0.0, 1.2, 1.0], [0.0, 0.8, -3.0])
    depth, k_render, world, pixels = correspondences(scene, render, goal, size, rng, outliers=0.1)
    k_goal = intrinsics(size, size, HFOV)
    goal_small = render_poses(tensors, None, [goal], intrinsics(64, 64, HFOV), 64, 64).rgb[0].astype(np.float32) / 255
    for params, fitting in ((FIT, (1,)), (PARAMS, ())):
        localizer = GoalLocalizer(params, tensors, members, depth[None], render[None], k_render, seed=0)
        found = localizer.localize(goal_small, k_goal, size, [(0, world, pixels)], [0, 1])
        assert found is not None and found.fitting == fitting
        assert rank_by_visibility(found.visibility, params.min_visible)[0] == 0  # the centre copy is the most visible
        picked = rank_by_visibility(found.selectable(), params.min_visible)[0]
        assert picked == (1 if fitting else 0)
    assert found.coverage == {}  # no fit test: nothing estimated
