"""The headless mesh renderer against a slow reference ray caster, and its camera conventions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from steps.geometry import intrinsics, look_at_rotation, pose_matrix, quat_from_yaw
from steps.world.render import MeshObject, MeshRenderer
from steps.world.mesh import box


def _plain(value: int) -> np.ndarray:
    return np.full((8, 8, 3), value, np.uint8)


def _scene() -> list[MeshObject]:
    rng = np.random.default_rng(3)
    objects = [MeshObject(1, [box((10, 0.02, 10), (0, -0.01, 0), 0, faces="+y")], [_plain(90)])]
    for k in range(6):
        size = tuple(rng.uniform(0.3, 1.0, 3))
        centre = (rng.uniform(-2, 2), size[1] / 2, rng.uniform(-4, -1))
        objects.append(MeshObject(k + 2, [box(size, centre, 0)], [_plain(40 * k + 30)]))
    return objects


def _ray_cast(objects: list[MeshObject], c2w: np.ndarray, width: int, height: int, hfov: float):
    """Slow reference: Moller-Trumbore over every triangle, pixel centres, planar depth."""
    k = intrinsics(width, height, hfov)
    u, v = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    # Habitat camera: +x right, +y up, looks along -z.
    dirs_cam = np.stack([(u - k[0, 2]) / k[0, 0], -(v - k[1, 2]) / k[1, 1], -np.ones_like(u)], axis=-1).reshape(-1, 3)
    dirs = dirs_cam @ c2w[:3, :3].T
    origin = c2w[:3, 3]
    best_t = np.full(len(dirs), np.inf)
    best_id = np.zeros(len(dirs), np.int32)
    for obj in objects:
        for prim in obj.primitives:
            for tri in prim.positions[prim.indices.astype(int)]:
                e1, e2 = tri[1] - tri[0], tri[2] - tri[0]
                p = np.cross(dirs, e2)
                det = p @ e1
                ok = np.abs(det) > 1e-12
                inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
                s = origin - tri[0]
                bu = (p @ s) * inv
                q = np.cross(s, e1)
                bv = (dirs @ q) * inv
                t = (q @ e2) * inv
                hit = ok & (bu >= 0) & (bv >= 0) & (bu + bv <= 1) & (t > 1e-6) & (t < best_t)
                best_t[hit] = t[hit]
                best_id[hit] = obj.object_id
    depth = np.where(np.isfinite(best_t), best_t, 0.0)  # the ray's z component is -1: t is planar depth
    return depth.reshape(height, width), best_id.reshape(height, width)


@pytest.fixture(scope="module")
def renderer():
    r = MeshRenderer(_scene())
    yield r
    r.release()


def test_matches_reference_ray_caster(renderer):
    eye = np.array([0.3, 1.2, 1.5])
    c2w = np.eye(4)
    c2w[:3, :3] = look_at_rotation(eye, np.array([0.0, 0.4, -2.5]))
    c2w[:3, 3] = eye
    width, height, hfov = 48, 36, 70.0
    out = renderer.render(c2w, width, height, hfov)
    depth, ids = _ray_cast(_scene(), c2w, width, height, hfov)
    agree = out.object_id == ids
    assert agree.mean() > 0.97  # disagreements only on silhouette edges
    both = agree & (ids > 0)
    np.testing.assert_allclose(out.depth[both], depth[both], rtol=2e-3, atol=2e-3)
    assert (out.depth[ids == 0] == 0).all()


def test_depth_is_planar_and_rows_start_at_the_top():
    wall = MeshObject(5, [box((20, 20, 0.1), (0, 0, -3.05), 0)], [_plain(200)])
    floor = MeshObject(6, [box((20, 0.02, 20), (0, -1.01, 0), 0, faces="+y")], [_plain(50)])
    r = MeshRenderer([wall, floor])
    c2w = pose_matrix(np.zeros(3), quat_from_yaw(0.0))
    out = r.render(c2w, 64, 48, 90.0)
    top = out.depth[:8]
    np.testing.assert_allclose(top, 3.0, atol=1e-4)  # a fronto-parallel wall: constant planar depth
    assert (out.object_id[:8] == 5).all() and (out.object_id[-1] == 6).all()  # floor at the bottom
    r.release()


def test_only_objects_and_turning(renderer):
    c2w = pose_matrix(np.array([0.0, 1.0, 1.0]), quat_from_yaw(0.0))
    alone = renderer.render(c2w, 40, 30, 90.0, only_objects={1})
    assert set(np.unique(alone.object_id)) <= {0, 1}
    turned = renderer.render(pose_matrix(np.array([0.0, 1.0, 1.0]), quat_from_yaw(math.pi)), 40, 30, 90.0)
    assert not (set(np.unique(turned.object_id)) - {0, 1})  # behind the camera there are no boxes


def test_renders_are_deterministic(renderer):
    c2w = pose_matrix(np.array([0.5, 1.0, 0.5]), quat_from_yaw(0.2))
    a = renderer.render(c2w, 64, 64, 80.0)
    b = renderer.render(c2w, 64, 64, 80.0)
    assert (a.rgb == b.rgb).all() and (a.depth == b.depth).all()


def test_two_renderers_in_one_process_do_not_interfere():
    first = MeshRenderer(_scene())
    c2w = pose_matrix(np.array([0.0, 1.0, 1.0]), quat_from_yaw(0.1))
    before = first.render(c2w, 32, 24, 80.0)
    second = MeshRenderer([MeshObject(9, [box((1, 1, 1), (0, 1, -2), 0)], [_plain(10)])])
    second.render(c2w, 32, 24, 80.0)
    after = first.render(c2w, 32, 24, 80.0)
    assert (before.object_id == after.object_id).all() and np.array_equal(before.depth, after.depth)
    second.release()
    first.release()


def test_torch_after_a_gl_context_does_not_crash():
    """Triton (pulled in by torchvision.ops) after an llvmpipe context used to segfault the process."""
    import subprocess
    import sys

    code = ("import numpy as np; from steps.world.render import MeshRenderer, MeshObject; from steps.world.mesh import box; "
            "r = MeshRenderer([MeshObject(1, [box((1, 1, 1), (0, 0, -3), 0)], [np.full((8, 8, 3), 9, np.uint8)])]); "
            "r.render(np.eye(4), 16, 16, 60.0); import torchvision.ops; print('ok')")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0 and "ok" in result.stdout, result.stderr[-2000:]
