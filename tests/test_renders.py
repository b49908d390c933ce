"""The render stage: the paper's NVS poses in our conventions, object-centred views, renders.h5, the CLI.

Pose maths is tested on synthetic cameras (exactly); the renderer and the stage on the tiny
world's real map (built by the workflow) with instances from the instance stage's core.
"""

from __future__ import annotations

import json
import math

import cv2
import h5py
import numpy as np
import pytest
import torch

from steps.geometry import (
    c2w_habitat_to_w2c_opencv,
    intrinsics,
    pose_matrix,
    quat_from_yaw,
)
from steps.instances import DepthFrame, SensorCamera
from steps.params import build
from steps.renders import (
    RenderParams,
    RenderSet,
    RendersFileError,
    augment,
    novel_view,
    nvs_angles,
    object_frame,
    read_renders,
    write_renders,
)
from steps.renders.__main__ import main as renders_main
from steps.renders.freespace import observed_free_counts, observed_free_counts_reference
from steps.renders.objectviews import (
    Candidate,
    ScoredCandidate,
    candidate_cameras,
    select_views,
)
from steps.renders.render import MapTensors, member_logits, render_poses
from tests.conftest import REPO, TINY_CONFIG

# ----------------------------------------------------------------------------- NVS poses


def level_camera(rng) -> np.ndarray:
    """A habitat camera 1.31 m above the floor with a random yaw (our agent's cameras are level)."""
    return pose_matrix(np.array([rng.uniform(-3, 3), 1.31, rng.uniform(-3, 3)]), quat_from_yaw(rng.uniform(-np.pi, np.pi)))


def object_in_view(rng, c2w: np.ndarray) -> np.ndarray:
    """A world point 0.6-2.5 m in front of the camera, off-centre, below or at camera height."""
    offset = np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.9, 0.1), -rng.uniform(0.6, 2.5)])  # habitat camera
    return c2w[:3, :3] @ offset + c2w[:3, 3]


def in_camera(c2w: np.ndarray, point: np.ndarray) -> np.ndarray:
    """[3]: a world point in the habitat camera frame."""
    return (np.linalg.inv(c2w) @ np.append(point, 1.0))[:3]


CASES = [(frame, direction, theta) for frame in ("paper", "level") for direction in ("horizontal", "vertical")
         for theta in (15.0, -15.0, 30.0, -30.0)]


@pytest.mark.parametrize("frame,direction,theta", CASES)
def test_novel_camera_sees_the_centre_where_the_training_camera_did(frame, direction, theta):
    """The motion is rigid about the centre: same camera-frame position (same pixel, same distance),
    a proper rotation, and the camera centre on the sphere around the object."""
    rng = np.random.default_rng(7)
    k = intrinsics(240, 320, 42.0)
    for _ in range(20):
        c2w = level_camera(rng)
        centre = object_in_view(rng, c2w)
        novel = novel_view(c2w, object_frame(c2w, centre, frame), direction, theta)
        np.testing.assert_allclose(in_camera(novel, centre), in_camera(c2w, centre), atol=1e-9)
        assert np.linalg.norm(novel[:3, 3] - centre) == pytest.approx(np.linalg.norm(c2w[:3, 3] - centre), abs=1e-9)
        np.testing.assert_allclose(novel[:3, :3].T @ novel[:3, :3], np.eye(3), atol=1e-12)
        assert np.linalg.det(novel[:3, :3]) == pytest.approx(1.0, abs=1e-12)
        p0, p1 = (k @ (c2w_habitat_to_w2c_opencv(pose) @ np.append(centre, 1))[:3] for pose in (c2w, novel))
        np.testing.assert_allclose(p1[:2] / p1[2], p0[:2] / p0[2], atol=1e-6)
        assert not np.allclose(novel, c2w)  # it did move


def test_theta_zero_gives_the_training_pose_exactly():
    rng = np.random.default_rng(1)
    c2w = level_camera(rng)
    centre = object_in_view(rng, c2w)
    for frame in ("paper", "level"):
        o2w = object_frame(c2w, centre, frame)
        for direction in ("horizontal", "vertical"):
            assert np.array_equal(novel_view(c2w, o2w, direction, 0.0), c2w)
            # the formula itself (no shortcut) agrees to rounding
            np.testing.assert_allclose(o2w @ np.eye(4) @ np.linalg.inv(o2w) @ c2w, c2w, atol=1e-12)
        poses = augment(c2w, centre, 5, 15.0, "both", frame)
        assert poses[0].direction == "none" and poses[0].theta_deg == 0.0 and np.array_equal(poses[0].c2w, c2w)


def test_paper_object_frame_is_the_look_at_frame_of_the_training_camera():
    """Built through the OpenCV camera as the paper writes it (forward = t^o_c, up = [0, -1, 0]), it is
    the world-space look-at frame with the camera's up: columns (right = up x forward, up', forward)."""
    rng = np.random.default_rng(2)
    for _ in range(10):
        c2w = level_camera(rng)
        centre = object_in_view(rng, c2w)
        o2w = object_frame(c2w, centre, "paper")
        forward = (centre - c2w[:3, 3]) / np.linalg.norm(centre - c2w[:3, 3])
        camera_up = c2w[:3, 1]  # habitat camera +y = OpenCV camera -y, in the world
        right = np.cross(camera_up, forward)
        right /= np.linalg.norm(right)
        np.testing.assert_allclose(o2w[:3, :3], np.stack([right, np.cross(forward, right), forward], 1), atol=1e-12)
        np.testing.assert_allclose(o2w[:3, 3], centre)
        assert np.linalg.det(o2w[:3, :3]) == pytest.approx(1.0)
        level = object_frame(c2w, centre, "level")
        np.testing.assert_allclose(level[:3, 1], [0.0, 1.0, 0.0])  # up exact, forward on the floor plane
        assert level[1, 2] == pytest.approx(0.0, abs=1e-12)


def test_horizontal_views_keep_the_height_with_a_level_frame_and_not_with_the_papers():
    """Level frame: height and roll kept exactly. The paper's frame (forward exact) orbits about an axis
    tilted by the elevation e of the line of sight: the height above the object shrinks by cos(theta),
    i.e. the camera drops d sin(e) (1 - cos theta), and the image rolls; exact when the object is at
    camera height."""
    c2w = pose_matrix(np.array([0.0, 1.31, 0.0]), quat_from_yaw(0.3))
    below = c2w[:3, :3] @ np.array([0.1, -0.7, -1.5]) + c2w[:3, 3]
    level_height = c2w[:3, :3] @ np.array([0.1, 0.0, -1.5]) + c2w[:3, 3]
    theta = 15.0
    for centre in (below, level_height):
        novel = novel_view(c2w, object_frame(c2w, centre, "level"), "horizontal", theta)
        assert novel[1, 3] == pytest.approx(c2w[1, 3], abs=1e-12)
        assert novel[1, 0] == pytest.approx(0.0, abs=1e-12)  # camera x stays horizontal: no roll
    d = np.linalg.norm(below - c2w[:3, 3])
    sin_e = (c2w[1, 3] - below[1]) / d
    paper = novel_view(c2w, object_frame(c2w, below, "paper"), "horizontal", theta)
    drop = c2w[1, 3] - paper[1, 3]
    assert drop == pytest.approx(d * sin_e * (1 - math.cos(math.radians(theta))), rel=1e-9)
    assert drop > 0.01 and abs(paper[1, 0]) > 0.05  # about 2 cm lower and about 5 degrees of roll
    at_height = novel_view(c2w, object_frame(c2w, level_height, "paper"), "horizontal", theta)
    assert at_height[1, 3] == pytest.approx(c2w[1, 3], abs=1e-12)


def test_positive_theta_moves_the_camera_right_and_up():
    c2w = pose_matrix(np.array([0.0, 1.31, 0.0]), quat_from_yaw(0.0))  # looks along -z
    centre = np.array([0.0, 0.6, -1.5])
    for frame in ("paper", "level"):
        o2w = object_frame(c2w, centre, frame)
        right = novel_view(c2w, o2w, "horizontal", 15.0)[:3, 3] - c2w[:3, 3]
        up = novel_view(c2w, o2w, "vertical", 15.0)[:3, 3] - c2w[:3, 3]
        assert right @ c2w[:3, 0] > 0.3  # the camera's own right (+x)
        assert up[1] > 0.3


def test_nvs_counts_and_order():
    assert nvs_angles(1, 15.0) == [] and nvs_angles(3, 15.0) == [15.0, -15.0]
    assert nvs_angles(5, 15.0) == [15.0, -15.0, 30.0, -30.0]
    c2w = pose_matrix(np.array([0.0, 1.31, 0.0]), quat_from_yaw(0.0))
    centre = np.array([0.0, 0.6, -1.5])
    for n_v, direction, count in ((1, "both", 1), (3, "horizontal", 3), (5, "vertical", 5), (3, "both", 5),
                                  (5, "both", 9)):
        poses = augment(c2w, centre, n_v, 15.0, direction, "paper")
        assert len(poses) == count
    poses = augment(c2w, centre, 3, 15.0, "both", "paper", base_direction="orbit")
    assert [(p.direction, p.theta_deg) for p in poses] == [("orbit", 0.0), ("horizontal", 15.0), ("horizontal", -15.0),
                                                           ("vertical", 15.0), ("vertical", -15.0)]
    with pytest.raises(ValueError, match="parallel"):
        object_frame(c2w, c2w[:3, 3] + np.array([0.0, -1.0, 0.0]), "paper")


def test_rendered_blob_stays_at_its_pixel_in_novel_views():
    """With the real rasterizer: a blob at the object centre renders at the same pixel (its silhouette's
    centroid) and the same depth from every novel view, and a second blob elsewhere moves."""
    c2w = pose_matrix(np.array([0.2, 1.31, 0.4]), quat_from_yaw(0.5))
    centre = c2w[:3, :3] @ np.array([0.15, -0.5, -1.6]) + c2w[:3, 3]
    other = c2w[:3, :3] @ np.array([-0.4, 0.1, -2.5]) + c2w[:3, 3]
    tensors = MapTensors(torch.tensor(np.stack([centre, other]), dtype=torch.float32),
                         torch.log(torch.tensor([0.03, 0.03])), torch.tensor([4.0, 4.0]),
                         torch.tensor([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
    logits = member_logits(2, np.array([0]), torch.device("cpu"))
    poses = [p.c2w for p in augment(c2w, centre, 5, 15.0, "both", "paper")]
    out = render_poses(tensors, logits, poses, intrinsics(120, 160, 42.0), 120, 160)
    mask = out.object_mask(0.5)
    ys, xs = np.nonzero(mask[0])
    base_centroid = np.array([xs.mean(), ys.mean()])
    base_depth = out.depth[0][mask[0]].mean()
    for i in range(1, len(poses)):
        ys, xs = np.nonzero(mask[i])
        np.testing.assert_allclose([xs.mean(), ys.mean()], base_centroid, atol=0.05)
        assert out.depth[i][mask[i]].mean() == pytest.approx(base_depth, abs=1e-3)
        assert not np.array_equal(out.rgb[i][..., 1] > 100, out.rgb[0][..., 1] > 100)  # the other blob moved


def test_member_weight_counts_only_unoccluded_members():
    """The instance's pixels are where its own Gaussians show: a non-member blob in front hides them."""
    c2w = pose_matrix(np.array([0.0, 1.0, 0.0]), quat_from_yaw(0.0))
    member = np.array([0.0, 1.0, -2.0])
    blocker = np.array([0.0, 1.0, -1.0])
    base = {"log_radii": torch.log(torch.tensor([0.1, 0.15])), "logit_opacities": torch.tensor([6.0, 6.0]),
            "colours": torch.tensor([[1.0, 1.0, 1.0], [0.5, 0.5, 0.5]])}
    k = intrinsics(64, 64, 60.0)
    logits = member_logits(2, np.array([0]), torch.device("cpu"))
    hidden = render_poses(MapTensors(torch.tensor(np.stack([member, blocker]), dtype=torch.float32), **base), logits,
                          [c2w], k, 64, 64)
    aside = render_poses(MapTensors(torch.tensor(np.stack([member, blocker + [0.8, 0, 0]]), dtype=torch.float32),
                                    **base), logits, [c2w], k, 64, 64)
    assert aside.object_mask(0.5).sum() > 20
    assert hidden.object_mask(0.5).sum() < 0.2 * aside.object_mask(0.5).sum()
    assert hidden.silhouette[0, 32, 32] > 0.9 and hidden.depth[0, 32, 32] == pytest.approx(1.0, abs=0.02)


# ----------------------------------------------------------------------------- object-centred views


def box_depth_frames(rng, count: int, sensor: SensorCamera) -> list[DepthFrame]:
    """Level cameras inside an axis-aligned room [-3, 3] x [0, 2.5] x [-3, 3]; exact planar depth of its walls."""
    frames = []
    k_inv = np.linalg.inv(sensor.intrinsics)
    u, v = np.meshgrid(np.arange(sensor.width) + 0.5, np.arange(sensor.height) + 0.5)
    rays_cv = np.stack([u, v, np.ones_like(u)], -1) @ k_inv.T  # [H, W, 3], z = 1
    for i in range(count):
        c2w = pose_matrix(np.array([rng.uniform(-2, 2), 1.31, rng.uniform(-2, 2)]), quat_from_yaw(rng.uniform(-3, 3)))
        rays = (rays_cv * [1, -1, -1]) @ c2w[:3, :3].T  # world directions with camera z = 1
        origin = c2w[:3, 3]
        t = np.full(rays.shape[:2], np.inf)
        for axis, lo, hi in ((0, -3, 3), (1, 0, 2.5), (2, -3, 3)):
            with np.errstate(divide="ignore", invalid="ignore"):
                for bound in (lo, hi):
                    s = (bound - origin[axis]) / rays[..., axis]
                    t = np.where((s > 0) & (s < t), s, t)
        frames.append(DepthFrame(i, c2w, np.clip(t, sensor.depth_min, sensor.depth_max).astype(np.float32)))
    return frames


def test_observed_free_space_agrees_with_its_slow_twin_and_the_room():
    rng = np.random.default_rng(3)
    sensor = SensorCamera(intrinsics(48, 64, 42.0), 48, 64, 0.5, 5.0)
    frames = box_depth_frames(rng, 40, sensor)
    inside = np.column_stack([rng.uniform(-2.5, 2.5, 150), rng.uniform(0.3, 2.2, 150), rng.uniform(-2.5, 2.5, 150)])
    outside = inside + np.array([7.0, 0.0, 0.0])  # behind the +x wall
    points = np.concatenate([inside, outside])
    fast = observed_free_counts(points, frames, sensor, 0.1)
    assert np.array_equal(fast, observed_free_counts_reference(points, frames, sensor, 0.1))
    assert (fast[150:] == 0).all()  # never free behind a wall
    assert (fast[:150] > 0).mean() > 0.8  # most of the room was seen as free by some frame


def test_candidate_cameras_look_at_the_centre_and_selection_keeps_apart():
    params = build(RenderParams, json.loads(json.dumps(_renders_section())), "renders").object_views
    centre = np.array([1.0, 0.5, -2.0])
    cands = candidate_cameras(centre, 0.0, params)
    assert len(cands) == len(params.heights) * len(params.distances) * round(360 / params.azimuth_step)
    for c in cands:
        look = c.c2w[:3, :3] @ np.array([0.0, 0.0, -1.0])
        np.testing.assert_allclose(look, (centre - c.c2w[:3, 3]) / np.linalg.norm(centre - c.c2w[:3, 3]), atol=1e-12)
        assert c.c2w[1, 0] == pytest.approx(0.0, abs=1e-12)  # no roll
        assert min(abs(c.c2w[1, 3] - h) for h in params.heights) < 1e-12
        assert np.hypot(*(c.c2w[[0, 2], 3] - centre[[0, 2]])) == pytest.approx(c.distance)
    scored = [ScoredCandidate(Candidate(np.eye(4), az, 1.0, 1.0), score, 0.1, visible, 1.0)
              for az, score, visible in ((0, 0.9, 1.0), (20, 0.95, 1.0), (90, 0.5, 1.0), (180, 0.99, 0.1),
                                         (200, 0.4, 1.0), (300, 0.0, 1.0))]
    kept = select_views(scored, params)  # min_separation 60, count 4, min_visible 0.5
    assert [s.candidate.azimuth_deg for s in kept] == [20, 90, 200]


# ----------------------------------------------------------------------------- renders.h5


def small_render_set(n: int = 3, h: int = 8, w: int = 6) -> RenderSet:
    rng = np.random.default_rng(0)
    return RenderSet(
        rgb=rng.integers(0, 255, (n, h, w, 3), dtype=np.uint8), depth=rng.random((n, h, w), dtype=np.float32),
        silhouette=rng.random((n, h, w)).astype(np.float16), object_mask=(rng.random((n, h, w)) > 0.5).astype(np.uint8),
        instance=np.arange(n, dtype=np.int32), category=["chair"] * n, view_rank=np.zeros(n, np.int32),
        base=np.arange(n, dtype=np.int32), source_frame=np.arange(n, dtype=np.int64), direction=["none"] * n,
        theta_deg=np.zeros(n), c2w=np.tile(np.eye(4), (n, 1, 1)), distance=np.ones(n),
        object_pixels=np.full(n, 4, np.int64), camera_free=np.ones(n, np.uint8), intrinsics=intrinsics(w, h, 42.0))


def test_renders_file_round_trip_and_errors_name_the_file(tmp_path):
    path = tmp_path / "renders.h5"
    original = small_render_set()
    write_renders(path, original, {"scene": "s", "params": {"a": 1}})
    back = read_renders(path)
    for name in ("rgb", "depth", "silhouette", "object_mask", "instance", "c2w", "object_pixels", "intrinsics"):
        assert np.array_equal(getattr(back, name), getattr(original, name)), name
    assert back.category == original.category and back.attrs["params"] == {"a": 1} and back.attrs["render_count"] == 3
    header = read_renders(path, images=False)
    assert len(header) == 3 and header.rgb.shape == (0, 8, 6, 3)
    masks_only = read_renders(path, images=("object_mask",))  # what score object_inliers reads
    assert np.array_equal(masks_only.object_mask, original.object_mask) and masks_only.rgb.shape == (0, 8, 6, 3)
    with pytest.raises(ValueError, match="unknown image fields"):
        read_renders(path, images=("mask",))
    empty = tmp_path / "empty.h5"
    write_renders(empty, small_render_set(0), {})
    assert len(read_renders(empty)) == 0
    with pytest.raises(RendersFileError, match="missing.h5"):
        read_renders(tmp_path / "missing.h5")
    (tmp_path / "junk.h5").write_bytes(b"not hdf5")
    with pytest.raises(RendersFileError, match="junk.h5"):
        read_renders(tmp_path / "junk.h5")
    with h5py.File(path, "a") as f:
        del f["renders/theta_deg"]
    with pytest.raises(RendersFileError, match=r"renders\.h5.*theta_deg"):
        read_renders(path)
    with pytest.raises(ValueError, match="rows"):
        bad = small_render_set()
        bad.direction = ["none"]
        write_renders(tmp_path / "bad.h5", bad, {})
    assert not (tmp_path / "bad.h5").exists()


def test_renders_package_does_not_import_the_world():
    from tests.test_architecture import STEPS, _imports, _unit

    offenders = [str(p) for p in (STEPS / "renders").rglob("*.py") if any(_unit(n) == "world" for n in _imports(p))]
    assert not offenders


# ----------------------------------------------------------------------------- the tiny world's map


def _renders_section(**overrides) -> dict:
    from steps import config as cfg

    section = cfg.load(cfg.DEFAULT_CONFIG_PATH, [TINY_CONFIG])["renders"]
    section = json.loads(json.dumps(section))
    for key, value in overrides.items():
        if isinstance(value, dict):
            section[key].update(value)
        else:
            section[key] = value
    return section


@pytest.fixture(scope="module")
def tiny_inputs(tiny_map_rule, tiny_exploration, tmp_path_factory):
    """(checkpoint, instances.h5, observations.h5) of the tiny world: instances by the instance stage's core."""
    from steps import config as cfg
    from steps.instances import InstanceParams
    from steps.instances.run import Outputs, run_stage

    config = cfg.load(cfg.DEFAULT_CONFIG_PATH, [TINY_CONFIG])
    out = tmp_path_factory.mktemp("tiny_renders")
    checkpoint, observations = tiny_map_rule / "gaussians.pt", tiny_exploration / "observations.h5"
    run_stage(checkpoint, observations, build(InstanceParams, config["instances"], "instances"),
              Outputs(out / "instances.h5"))
    return checkpoint, out / "instances.h5", observations


def run_cli(tiny_inputs, out, *extra, overrides: dict | None = None) -> int:
    """The renders CLI on the tiny map; training views with their NVS unless ``overrides`` say
    otherwise (the object-centred views have tests of their own)."""
    checkpoint, instances, observations = tiny_inputs
    args = ["--checkpoint", str(checkpoint), "--instances", str(instances), "--observations", str(observations),
            "--out", str(out), "--configfile", str(REPO / "config" / "config.yaml"), str(TINY_CONFIG), "--no-progress",
            *extra]
    args += ["--renders-json", json.dumps({"view_source": "training", **(overrides or {})})]
    return renders_main(args)


@pytest.fixture(scope="module")
def tiny_renders(tiny_inputs, tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny_renders_out")
    assert run_cli(tiny_inputs, out / "renders.h5", "--figure", str(out / "renders.png"),
                   overrides={"nvs": {"n_v": 3, "direction": "both"}}) == 0
    return out


def test_tiny_map_renders_every_instance_with_its_nvs(tiny_renders, tiny_inputs):
    from steps.explore.store import ObservationReader
    from steps.instances import read_instances

    _, instances_path, observations = tiny_inputs
    renders = read_renders(tiny_renders / "renders.h5")
    instance_set = read_instances(instances_path)
    assert renders.rgb.shape[1:] == (320, 240, 3) and renders.depth.dtype == np.float32
    assert renders.attrs["rgb_source"] == "map" and renders.attrs["scene"]
    expected = sum(min(3, len(v)) * 5 for v in instance_set.views)  # n_v 3, both: 5 per base view
    assert len(renders) == expected > 0
    assert set(renders.instance.tolist()) == {i.id for i, v in zip(instance_set.instances, instance_set.views) if v}
    with ObservationReader(observations) as reader:
        for i in range(len(renders)):
            b = renders.base[i]
            assert renders.direction[b] == "none" and renders.instance[b] == renders.instance[i]
            if renders.direction[i] == "none":
                assert b == i and renders.theta_deg[i] == 0.0
                assert np.array_equal(renders.c2w[i], reader.c2w[renders.source_frame[i]])  # the training pose, exactly
                view = instance_set.views[renders.instance[i]][renders.view_rank[i]]
                assert view.frame == renders.source_frame[i]
    base = np.array([d == "none" for d in renders.direction])
    assert (renders.object_pixels[base] > 0).mean() >= 0.8  # the instance shows in its training views
    assert np.array_equal(renders.object_pixels, renders.object_mask.reshape(len(renders), -1).sum(1))
    assert (renders.depth[renders.object_mask.astype(bool)] > 0).all()
    assert (tiny_renders / "renders.png").stat().st_size > 20_000


def test_tiny_map_base_render_resembles_its_training_frame(tiny_renders, tiny_inputs):
    """theta = 0 is the training pose: the render (the default's 70 deg) agrees with the recorded frame
    (the sensor's 42 deg) in the centre crop that the sensor's field of view covers, far better than
    with another instance's frame (our hfov, principal point and square-pixel conventions)."""
    from steps.explore.store import ObservationReader

    renders = read_renders(tiny_renders / "renders.h5")
    base = [i for i in range(len(renders)) if renders.direction[i] == "none"]
    with ObservationReader(tiny_inputs[2]) as reader:
        assert renders.attrs["hfov_deg"] == 70.0 and reader.hfov == 42.0
        share = math.tan(math.radians(reader.hfov) / 2) / math.tan(math.radians(renders.attrs["hfov_deg"]) / 2)
        crop_w, crop_h = round(240 * share), round(320 * share)  # [px] the sensor's view inside the render
        x0, y0 = (240 - crop_w) // 2, (320 - crop_h) // 2

        def error(i, frame):
            small = cv2.resize(reader[int(frame)].rgb, (crop_w, crop_h), interpolation=cv2.INTER_AREA)
            return np.abs(renders.rgb[i, y0:y0 + crop_h, x0:x0 + crop_w].astype(float) - small).mean()

        own = [error(i, renders.source_frame[i]) for i in base]
        other = [error(i, renders.source_frame[base[(j + len(base) // 2) % len(base)]]) for j, i in enumerate(base)]
    assert np.median(own) < 0.6 * np.median(other)


def test_tiny_map_renders_are_deterministic(tiny_renders, tiny_inputs, tmp_path):
    assert run_cli(tiny_inputs, tmp_path / "again.h5", overrides={"nvs": {"n_v": 3, "direction": "both"}}) == 0
    first, again = read_renders(tiny_renders / "renders.h5"), read_renders(tmp_path / "again.h5")
    for name in ("rgb", "depth", "object_mask", "c2w", "theta_deg"):
        assert np.array_equal(getattr(first, name), getattr(again, name)), name


def test_tiny_map_blocked_novel_views_are_flagged_and_can_be_dropped(tiny_renders, tiny_inputs, tmp_path):
    from steps.explore.store import ObservationReader
    from steps.instances.run import depth_frames, sensor_camera
    from steps.mapping.checkpoint import load_checkpoint
    from steps.renders.freespace import FreeSpace

    kept = read_renders(tiny_renders / "renders.h5", images=False)
    base = np.array([d == "none" for d in kept.direction])
    assert kept.camera_free[base].all()
    params = build(RenderParams, _renders_section(), "renders")
    with ObservationReader(tiny_inputs[2]) as reader:
        free_space = FreeSpace(list(depth_frames(reader, range(len(reader)))), sensor_camera(reader),
                               load_checkpoint(tiny_inputs[0]), params.free_space)
        assert np.array_equal(kept.camera_free[~base].astype(bool), free_space.free(kept.c2w[~base, :3, 3]))
    blocked = int((kept.camera_free == 0).sum())
    assert kept.attrs["view_stats"]["novel_views_blocked"] == blocked
    assert run_cli(tiny_inputs, tmp_path / "dropped.h5", overrides={"nvs": {"n_v": 3, "direction": "both",
                                                                           "drop_blocked": True}}) == 0
    dropped = read_renders(tmp_path / "dropped.h5", images=False)
    assert len(dropped) == len(kept) - blocked and dropped.camera_free.all()
    for i in range(len(dropped)):
        b = dropped.base[i]
        assert dropped.direction[b] == "none" and dropped.instance[b] == dropped.instance[i]
        assert dropped.source_frame[b] == dropped.source_frame[i]


def test_tiny_map_object_centred_views_stand_in_observed_free_space(tiny_inputs, tmp_path):
    from steps.explore.store import ObservationReader
    from steps.instances.run import depth_frames, sensor_camera

    assert run_cli(tiny_inputs, tmp_path / "oc.h5", overrides={"view_source": "object_centred",
                                                                "nvs": {"n_v": 1}}) == 0
    renders = read_renders(tmp_path / "oc.h5")
    assert len(renders) > 0 and set(renders.direction) == {"orbit"}
    assert (renders.view_rank == -1).all() and (renders.source_frame == -1).all()
    assert renders.attrs["view_stats"]["object_views"]["chosen"] == len(renders)
    assert (renders.object_pixels > 0).all()
    with ObservationReader(tiny_inputs[2]) as reader:
        free = observed_free_counts(renders.c2w[:, :3, 3], depth_frames(reader, range(len(reader))),
                                    sensor_camera(reader), 0.1)
    assert (free >= 1).all()
    heights = renders.c2w[:, 1, 3]
    assert ((heights > 0.85) & (heights < 1.35)).all()


def test_tiny_map_gt_renders_come_from_the_simulator(tiny_inputs, tiny_world, tmp_path):
    """The oracle ablation: the simulator renders the same poses; at a training pose it reproduces the
    recorded frame (our pose, hfov and image-size conventions agree with the simulator's)."""
    from steps.explore.store import ObservationReader

    scene_dir = tiny_world.scene_paths.directory
    episodes = tiny_world.episodes_root / tiny_world.split / "content" / f"{tiny_world.scene}.json.gz"
    assert run_cli(tiny_inputs, tmp_path / "gt.h5", "--scene-dir", str(scene_dir), "--episodes", str(episodes),
                   overrides={"gt_renders": True, "hfov": 0, "nvs": {"n_v": 1}}) == 0  # the recorded frames' 42 deg
    renders = read_renders(tmp_path / "gt.h5")
    assert renders.attrs["rgb_source"] == "simulator" and len(renders) > 0
    with ObservationReader(tiny_inputs[2]) as reader:
        for i in range(min(len(renders), 6)):
            small = cv2.resize(reader[int(renders.source_frame[i])].rgb, (240, 320), interpolation=cv2.INTER_AREA)
            assert np.abs(renders.rgb[i].astype(float) - small).mean() < 6.0
    assert run_cli(tiny_inputs, tmp_path / "none.h5", overrides={"gt_renders": True}) == 2  # no --scene-dir
    assert not (tmp_path / "none.h5").exists()


def test_a_map_without_instances_gives_an_empty_renders_file(tiny_inputs, tmp_path):
    from steps.instances import write_instances

    write_instances(tmp_path / "none.h5", [], [], {"scene": "empty"})
    checkpoint, _, observations = tiny_inputs
    assert run_cli((checkpoint, tmp_path / "none.h5", observations), tmp_path / "r.h5", "--figure",
                   str(tmp_path / "r.png")) == 0
    renders = read_renders(tmp_path / "r.h5")
    assert len(renders) == 0 and renders.rgb.shape == (0, 320, 240, 3) and renders.attrs["instance_count"] == 0
    assert (tmp_path / "r.png").exists()


def test_bad_inputs_name_the_file(tiny_inputs, tmp_path, capsys):
    checkpoint, instances, observations = tiny_inputs
    assert run_cli((checkpoint, tmp_path / "nope.h5", observations), tmp_path / "r.h5") == 2
    assert "nope.h5" in capsys.readouterr().err
    assert run_cli((tmp_path / "nope.pt", instances, observations), tmp_path / "r.h5") == 2
    assert "nope.pt" in capsys.readouterr().err
    assert run_cli(tiny_inputs, tmp_path / "r.h5", overrides={"nvs": {"n_v": 4}}) == 2
    assert "n_v" in capsys.readouterr().err
    assert not (tmp_path / "r.h5").exists()
