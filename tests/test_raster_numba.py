"""The Numba fast path against the PyTorch reference: values, every gradient, edge cases."""

import math
import os
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest
import torch

from steps.raster import Camera, RasterSettings, label_image, rasterize, scalar_label_image
from steps.raster.numba.backend import camera_vector, project_splats
from steps.raster.numba.binning import bin_tiles
from steps.raster.numba.common import PROJECT_CHUNK, TILE_H, TILE_W, fexp
from steps.raster.scenes import GaussianScene, pinhole_camera, random_scene, room_scene
from tests.conftest import gradcheck_rasterizer


def gaussians_at_pixels(uv, z, r2d, opacity, cam, n_classes=2, seed=0, dtype=torch.float32):
    """Raw parameters of Gaussians that project to pixel coordinates ``uv`` with radius ``r2d``."""
    uv, z, r2d, opacity = (torch.as_tensor(t, dtype=torch.float64) for t in (uv, z, r2d, opacity))
    n = uv.shape[0]
    k = cam.intrinsics.double()
    f = 0.5 * (k[0, 0] + k[1, 1])
    x = (uv[:, 0] - k[0, 2]) * z / k[0, 0]
    y = (uv[:, 1] - k[1, 2]) * z / k[1, 1]
    g = torch.Generator().manual_seed(seed)
    return GaussianScene(torch.stack([x, y, z], 1).to(dtype), torch.log(r2d * z / f).to(dtype),
                         torch.logit(opacity).to(dtype),
                         torch.rand(n, 3, generator=g, dtype=torch.float64).to(dtype),
                         torch.randn(n, n_classes, generator=g, dtype=torch.float64).to(dtype))


def render_with_grads(scene: GaussianScene, cam, backend, settings=RasterSettings(), seed=1):
    """Outputs, and gradients of a fixed random linear loss, for every raw parameter."""
    p = scene.parameters()
    sem = p.semantic_logits if p.semantic_logits.shape[1] > 0 else None
    out = rasterize(p.means, p.log_radii, p.logit_opacities, p.colours, cam, sem, settings,
                    backend=backend)
    g = torch.Generator().manual_seed(seed)
    loss = sum((t * torch.randn(t.shape, generator=g, dtype=t.dtype)).sum() for t in
               (out.colour, out.depth, out.silhouette, out.semantics))
    loss.backward()
    grads = {"means": p.means.grad, "log_radii": p.log_radii.grad,
             "logit_opacities": p.logit_opacities.grad, "colours": p.colours.grad}
    if sem is not None:
        grads["semantic_logits"] = p.semantic_logits.grad
    images = {"colour": out.colour, "depth": out.depth, "silhouette": out.silhouette,
              "semantics": out.semantics}
    return {k: v.detach() for k, v in images.items()}, grads, out


def assert_rel_close(actual, expected, tol, name):
    """Norm-relative error below tol, and elementwise within tol of the largest magnitude."""
    assert actual.shape == expected.shape, name
    if expected.numel() == 0:
        return
    scale = expected.abs().max().clamp_min(1e-30)
    err = (actual - expected).norm() / expected.norm().clamp_min(1e-30)
    assert err <= tol, f"{name}: relative error {err:.3g} > {tol}"
    worst = (actual - expected).abs().max() / scale
    assert worst <= 20 * tol, f"{name}: max error {worst:.3g} of max |value|"


def compare_backends(scene, cam, settings=RasterSettings(), tol=1e-5):
    ref_img, ref_grads, ref_out = render_with_grads(scene, cam, "reference", settings)
    img, grads, out = render_with_grads(scene, cam, "numba", settings)
    assert out.backend == "numba" and ref_out.backend == "reference"
    for k in ref_img:
        assert_rel_close(img[k], ref_img[k], tol, k)
    for k in ref_grads:
        assert grads[k] is not None, k
        assert_rel_close(grads[k], ref_grads[k], tol, "grad " + k)
    assert torch.equal(out.stats.n_pixels, ref_out.stats.n_pixels)
    assert_rel_close(out.stats.weight_sum, ref_out.stats.weight_sum, tol, "weight_sum")
    torch.testing.assert_close(out.stats.radii2d, ref_out.stats.radii2d)
    return out


@pytest.mark.parametrize("seed,n,width,height,classes", [
    (0, 300, 40, 30, 3),
    (1, 1000, 37, 29, 0),  # image sizes that are not multiples of the tile size
    (2, 200, 64, 48, 5),
])
def test_random_scenes_match_reference(seed, n, width, height, classes):
    scene = random_scene(n, n_classes=classes, seed=seed, width=width)
    compare_backends(scene, pinhole_camera(width, height))


def test_room_scene_matches_reference():
    compare_backends(room_scene(3000, n_classes=4, seed=0, ref_width=80), pinhole_camera(80, 60))


def test_rotated_skewed_camera_matches_reference():
    # A general pose and intrinsics with fx != fy and skew: both backends project the same way.
    a, b = 0.3, -0.2
    rx = torch.tensor([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    ry = torch.tensor([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    e = torch.eye(4)
    e[:3, :3] = rx @ ry
    e[:3, 3] = torch.tensor([0.1, -0.3, 0.4])
    k = torch.tensor([[42.0, 1.5, 19.0], [0.0, 36.0, 16.5], [0.0, 0.0, 1.0]])
    cam = Camera(k, e, 40, 30)
    scene = random_scene(600, n_classes=2, seed=11, width=40)
    world = torch.linalg.inv(e)  # place the frustum-sampled Gaussians in front of this camera
    means = scene.means @ world[:3, :3].T + world[:3, 3]
    compare_backends(GaussianScene(means, scene.log_radii, scene.logit_opacities, scene.colours,
                                   scene.semantic_logits), cam)


def test_equal_depth_grid_matches_reference():
    # A regular grid of overlapping splats at exactly the same depth: ties broken by index.
    cam = pinhole_camera(48, 32)
    ys, xs = torch.meshgrid(torch.arange(2.0, 32.0, 3.0), torch.arange(1.5, 48.0, 2.5), indexing="ij")
    uv = torch.stack([xs.flatten(), ys.flatten()], 1)
    n = uv.shape[0]
    scene = gaussians_at_pixels(uv, torch.full((n,), 2.0), torch.full((n,), 2.0),
                                torch.linspace(0.2, 0.9, n), cam)
    compare_backends(scene, cam)


def test_border_huge_and_subpixel_splats_match_reference():
    cam = pinhole_camera(40, 30)
    uv = torch.tensor([[-5.0, 10.0], [45.0, 3.0], [20.0, -8.0], [12.0, 33.0],  # outside, reaching in
                       [-200.0, 15.0], [20.0, 400.0],  # far outside
                       [20.0, 15.0], [5.5, 5.5], [30.25, 20.75], [33.0, 7.0]])
    r2d = torch.tensor([6.0, 4.0, 9.0, 5.0, 3.0, 3.0, 400.0, 0.05, 0.3, 0.6])  # huge, sub-pixel
    z = torch.tensor([1.0, 1.5, 2.0, 2.5, 1.0, 1.0, 3.0, 0.7, 0.8, 0.9])
    o = torch.tensor([0.9, 0.8, 0.7, 0.6, 0.9, 0.9, 0.5, 0.95, 0.95, 0.95])
    out = compare_backends(gaussians_at_pixels(uv, z, r2d, o, cam), cam)
    assert out.stats.n_pixels[4] == 0 and out.stats.n_pixels[5] == 0
    assert out.stats.n_pixels[6] == 40 * 30 and out.stats.n_pixels[7] == 1


def test_faint_splats_match_reference():
    # Below o_faint = alpha_min exp(cutoff^2 / 2) the box shrinks to where alpha >= alpha_min
    # (log o from the logit, with a margin): equal pixel counts mean no box cut off a drawn pixel.
    cam = pinhole_camera(48, 40)
    g = torch.Generator().manual_seed(4)
    n = 400
    uv = torch.rand(n, 2, generator=g, dtype=torch.float64) * torch.tensor([48.0, 40.0])
    r2d = 0.4 + 5.0 * torch.rand(n, generator=g, dtype=torch.float64)
    o = torch.exp(torch.empty(n, dtype=torch.float64).uniform_(math.log(0.9 / 255), math.log(0.36),
                                                                  generator=g))
    z = 1.0 + torch.rand(n, generator=g, dtype=torch.float64)
    out = compare_backends(gaussians_at_pixels(uv, z, r2d, o, cam), cam)
    assert (out.stats.n_pixels > 0).sum() > n // 2


def test_non_finite_gaussians_are_dropped():
    cam = pinhole_camera(20, 16)
    means = torch.tensor([[math.nan, 0.0, 1.0], [0.0, math.inf, 1.0], [0.0, 0.0, 1.0],
                          [0.05, 0.0, 1.0]])
    log_radii = torch.tensor([-3.0, -3.0, math.inf, -math.inf])
    p = GaussianScene(means, log_radii, torch.zeros(4), torch.ones(4, 3),
                      torch.zeros(4, 2)).parameters()
    out = rasterize(p.means, p.log_radii, p.logit_opacities, p.colours, cam, p.semantic_logits,
                    backend="numba")
    assert (out.silhouette == 0).all() and (out.stats.n_pixels == 0).all()


def test_opaque_stack_matches_reference():
    # Fully opaque layers: alpha clamps to 0.99 and pixels stop after the first layer (float32).
    cam = pinhole_camera(24, 20)
    n = 12
    uv = torch.tensor([[12.0, 10.0]]).repeat(n, 1) + 0.3 * torch.randn(n, 2,
                                                                      generator=torch.Generator().manual_seed(0))
    scene = gaussians_at_pixels(uv, torch.linspace(1.0, 3.0, n), torch.full((n,), 300.0),
                                torch.full((n,), 0.9999), cam)
    out = compare_backends(scene, cam)
    assert torch.allclose(out.silhouette, torch.full_like(out.silhouette, 0.99))
    assert out.stats.n_pixels[0] == 24 * 20 and (out.stats.n_pixels[1:] == 0).all()


def test_gaussians_behind_camera_or_at_near_plane_are_dropped():
    cam = pinhole_camera(20, 16)
    p = GaussianScene(torch.tensor([[0.0, 0.0, -1.0], [0.1, 0.0, 0.005], [0.0, 0.0, 0.0]]),
                      torch.zeros(3), torch.zeros(3), torch.ones(3, 3), torch.zeros(3, 2)).parameters()
    out = rasterize(p.means, p.log_radii, p.logit_opacities, p.colours, cam, p.semantic_logits,
                    backend="numba")
    assert (out.silhouette == 0).all() and (out.stats.n_pixels == 0).all()
    (out.colour.sum() + out.depth.sum() + out.semantics.sum()).backward()
    for t in (p.means, p.log_radii, p.logit_opacities, p.colours, p.semantic_logits):
        assert t.grad is not None and (t.grad == 0).all() and torch.isfinite(t.grad).all()


def test_zero_gaussians():
    cam = pinhole_camera(20, 16)
    p = GaussianScene(torch.zeros(0, 3), torch.zeros(0), torch.zeros(0), torch.zeros(0, 3),
                      torch.zeros(0, 4)).parameters()
    out = rasterize(p.means, p.log_radii, p.logit_opacities, p.colours, cam, p.semantic_logits,
                    backend="numba")
    assert out.colour.shape == (16, 20, 3) and out.semantics.shape == (16, 20, 4)
    assert (out.colour == 0).all() and (out.silhouette == 0).all()
    (out.colour.sum() + out.silhouette.sum()).backward()
    assert p.means.grad.shape == (0, 3)


def test_float64_fast_path_equals_reference():
    scene = random_scene(300, n_classes=3, seed=5, width=40, dtype=torch.float64)
    compare_backends(scene, pinhole_camera(40, 30, dtype=torch.float64), tol=1e-10)


def test_fast_path_gradcheck_float64():
    assert gradcheck_rasterizer("numba", n_classes=2)


def test_float32_gradients_match_finite_differences_of_float64():
    # The float32 kernels (polynomial exp) against central differences of the float64 path.
    scene = random_scene(6, n_classes=2, seed=4, width=12, radius_px_range=(1.5, 3.0))
    fields = ("means", "log_radii", "logit_opacities", "colours", "semantic_logits")
    weights = torch.randn(9, 12, 3 + 1 + 1 + 2, generator=torch.Generator().manual_seed(1),
                          dtype=torch.float64)

    def loss(params, dtype):
        cam = pinhole_camera(12, 9, dtype=dtype)
        out = rasterize(*params[:4], cam, params[4], backend="numba")
        stacked = torch.cat([out.colour, out.depth[..., None], out.silhouette[..., None],
                             out.semantics], -1)
        return (stacked * weights.to(dtype)).sum()

    p32 = [getattr(scene, f).detach().clone().requires_grad_() for f in fields]
    loss(p32, torch.float32).backward()
    p64 = [getattr(scene, f).double() for f in fields]
    eps = 1e-6
    for j, name in enumerate(fields):
        fd = torch.zeros_like(p64[j])
        for idx in range(fd.numel()):
            plus = [t.clone() for t in p64]
            minus = [t.clone() for t in p64]
            plus[j].view(-1)[idx] += eps
            minus[j].view(-1)[idx] -= eps
            fd.view(-1)[idx] = (loss(plus, torch.float64) - loss(minus, torch.float64)) / (2 * eps)
        assert_rel_close(p32[j].grad.double(), fd, 1e-4, name)


def test_deterministic_and_independent_of_thread_count():
    # More splats than one projection chunk (PROJECT_CHUNK), so that several chunks are counted
    # and placed by different threads.
    scene = random_scene(2 * PROJECT_CHUNK + 700, n_classes=2, seed=7, width=64)
    cam = pinhole_camera(64, 48)
    before = numba.get_num_threads()
    try:
        runs = []
        for threads in (before, 1, before):
            numba.set_num_threads(threads)
            runs.append(render_with_grads(scene, cam, "numba"))
    finally:
        numba.set_num_threads(before)
    for img, grads, _ in runs[1:]:
        for k in img:
            assert torch.equal(img[k], runs[0][0][k]), k
        for k in grads:
            assert torch.equal(grads[k], runs[0][1][k]), k


def test_batched_cameras_equal_single_renders():
    scene = random_scene(400, n_classes=2, seed=8, width=32)
    cams = [pinhole_camera(32, 24)]
    e = torch.eye(4)
    e[:3, 3] = torch.tensor([0.2, -0.1, 0.3])
    cams.append(pinhole_camera(32, 24, world_to_camera=e))
    batch = type(cams[0])(torch.stack([c.intrinsics for c in cams]),
                          torch.stack([c.world_to_camera for c in cams]), 32, 24)
    out = rasterize(scene.means, scene.log_radii, scene.logit_opacities, scene.colours, batch,
                    scene.semantic_logits, backend="numba")
    assert out.colour.shape == (2, 24, 32, 3) and out.stats.n_pixels.shape == (2, 400)
    for b, cam in enumerate(cams):
        single = rasterize(scene.means, scene.log_radii, scene.logit_opacities, scene.colours, cam,
                           scene.semantic_logits, backend="numba")
        assert torch.equal(out.colour[b], single.colour)
        assert torch.equal(out.semantics[b], single.semantics)


def test_semantics_and_label_helpers():
    cam = pinhole_camera(16, 12)
    uv = torch.tensor([[4.0, 6.0], [12.0, 6.0]])
    scene = gaussians_at_pixels(uv, torch.tensor([1.0, 1.0]), torch.tensor([2.0, 2.0]),
                                torch.tensor([0.99, 0.99]), cam, n_classes=3)
    logits = torch.tensor([[10.0, -10.0, -10.0], [-10.0, -10.0, 10.0]])
    out = rasterize(scene.means, scene.log_radii, scene.logit_opacities, scene.colours, cam,
                    logits, backend="numba")
    torch.testing.assert_close(out.semantics.sum(-1), out.silhouette, rtol=1e-5, atol=1e-6)
    labels = label_image(out.semantics, out.silhouette)
    assert labels[6, 4] == 0 and labels[6, 12] == 2 and labels[0, 0] == -1
    scalar = scalar_label_image(out.semantics)
    torch.testing.assert_close(scalar[6, 12], 2.0 * out.silhouette[6, 12], rtol=1e-4, atol=1e-5)


def test_large_room_scene_matches_reference():
    # Several projection chunks: the per-chunk entry counts and offsets of the binning.
    n = 2 * PROJECT_CHUNK + 1500
    compare_backends(room_scene(n, seed=3, ref_width=96), pinhole_camera(96, 72))


def _bin_twin(boxes, visible, depths, n_tiles_x, n_tiles_y):
    """Slow twin of bin_tiles: every visible splat in every tile its pixel box touches, each
    tile sorted by (depth, index); slots splat-major, a splat's tiles in row-major order."""
    tiles = [[] for _ in range(n_tiles_x * n_tiles_y)]
    splat_tiles = [[] for _ in range(len(boxes))]
    for i in np.flatnonzero(visible):
        x0, x1, y0, y1 = (int(b) for b in boxes[i])
        for ty in range(y0 // TILE_H, y1 // TILE_H + 1):
            for tx in range(x0 // TILE_W, x1 // TILE_W + 1):
                tiles[ty * n_tiles_x + tx].append(i)
                splat_tiles[i].append(ty * n_tiles_x + tx)
    tile_start = np.cumsum([0] + [len(t) for t in tiles])
    splat_start = np.cumsum([0] + [len(t) for t in splat_tiles])
    slot_of = {(i, t): splat_start[i] + k for i in range(len(boxes))
               for k, t in enumerate(splat_tiles[i])}
    entry_splat = [i for tile in tiles for i in sorted(tile, key=lambda i: (depths[i], i))]
    tile_of_entry = np.repeat(np.arange(len(tiles)), np.diff(tile_start))
    entry_slot = [slot_of[(i, t)] for i, t in zip(entry_splat, tile_of_entry)]
    slot_splat = np.repeat(np.arange(len(boxes)), np.diff(splat_start))
    return tile_start, np.array(entry_splat), splat_start, slot_splat, np.array(entry_slot)


@pytest.mark.parametrize("threads", [1, 2])
def test_binning_equals_a_slow_twin(threads):
    # Several projection chunks (their per-chunk counts and offsets), equal depths (ties by
    # index), splats outside the image and behind the camera.
    n, width, height = 3 * PROJECT_CHUNK + 123, 80, 64
    scene = room_scene(n, seed=2, ref_width=width)
    means = scene.means.detach().clone()
    means[::97, 2] = means[5, 2]  # equal depths where the camera looks along z
    means[::89] *= -1.0
    cam = pinhole_camera(width, height)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        p = project_splats(means.numpy(), scene.log_radii.detach().numpy().ravel(),
                           scene.logit_opacities.detach().numpy().ravel(),
                           scene.colours.detach().numpy(), np.zeros((n, 0), np.float32),
                           camera_vector(cam, torch.float32), width, height, RasterSettings())
        got = bin_tiles(p.boxes, p.visible, p.depth_keys(), p.n_tiles_x, p.n_tiles_y,
                        p.counts, p.chunk_entries)
    finally:
        numba.set_num_threads(before)
    visible, depths = p.visible, p.depths
    assert 0.5 * n < visible.sum() < n and len(np.unique(depths[visible])) < visible.sum()
    want = _bin_twin(p.boxes, visible, depths, p.n_tiles_x, p.n_tiles_y)
    names = ("tile_start", "entry_splat", "splat_start", "slot_splat", "entry_slot")
    for name, a, b in zip(names, got, want):
        assert np.array_equal(a, b), name


def test_memory_is_linear_in_entries_and_pixels():
    # The plan holds O(splats + tile entries + pixels) numbers, never splats x pixels.
    from steps.raster.numba.backend import build_plan, camera_vector

    scene = room_scene(20000, seed=1, ref_width=160)
    cam = pinhole_camera(160, 120)
    plan = build_plan(scene.means.detach().numpy(), scene.log_radii.detach().numpy().ravel(),
                      scene.logit_opacities.detach().numpy().ravel(),
                      scene.colours.detach().numpy(), np.zeros((20000, 0), np.float32),
                      camera_vector(cam, torch.float32), 160, 120, RasterSettings())
    n_entries = plan.entry_splat.shape[0]
    total = sum(a.size for a in vars(plan).values() if hasattr(a, "size"))
    assert total <= 20 * 20000 + 4 * n_entries + 4 * 160 * 120
    assert n_entries <= 4 * 20000  # one- or two-pixel splats touch few 8 x 32 tiles
    assert plan.tile_start.shape[0] == -(-160 // TILE_W) * -(-120 // TILE_H) + 1


def test_camera_gradients_are_refused():
    scene = random_scene(10, seed=0, width=16)
    cam = pinhole_camera(16, 12)
    cam = type(cam)(cam.intrinsics, cam.world_to_camera.clone().requires_grad_(), 16, 12)
    with pytest.raises(ValueError, match="camera"):
        rasterize(scene.means, scene.log_radii, scene.logit_opacities, scene.colours, cam,
                  backend="numba")


def test_float32_exp_polynomial_accuracy():
    """fexp (the float32 falloff) against exp: the accuracy its docstring promises where alpha is
    drawn, and positive, never NaN, far below (down to -1e18; those lanes are masked by
    selects)."""
    @numba.njit
    def fexp_all(x):
        out = np.empty_like(x)
        for i in range(x.shape[0]):
            out[i] = fexp(x[i])
        return out

    for lo, hi, tol in ((-4.5, 0.0, 1.1e-6), (-5.5, -4.5, 5e-6)):
        x = np.linspace(lo, hi, 200001).astype(np.float32)
        rel = fexp_all(x).astype(np.float64) / np.exp(x.astype(np.float64)) - 1.0
        assert np.abs(rel).max() < tol, (lo, hi, np.abs(rel).max())
    far = fexp_all(np.array([-20.0, -1e3, -1e8, -1e12, -1e18], np.float32))
    assert np.all(far > 0) and not np.any(np.isnan(far))


def test_phase_times_cover_every_numba_stage():
    from steps.raster.numba.backend import phase_times

    scene = random_scene(50, n_classes=2, seed=5, width=32).parameters()
    cam = pinhole_camera(32, 24)
    with phase_times() as times:
        out = rasterize(scene.means, scene.log_radii, scene.logit_opacities, scene.colours, cam,
                        scene.semantic_logits, backend="numba")
        (out.colour.sum() + out.depth.sum() + out.silhouette.sum()).backward()
    assert set(times) == {"project", "bin", "forward", "stats", "backward", "gradients"}
    assert all(v >= 0 for v in times.values())
    before = dict(times)
    rasterize(scene.means, scene.log_radii, scene.logit_opacities, scene.colours, cam,
              backend="numba")  # outside the block: nothing more is added
    assert times == before


def test_unwritten_entry_slots_are_never_read(monkeypatch):
    # Slots of entries that reached no pixel are left unwritten by the backward and skipped by
    # the sums: with every np.empty buffer filled with garbage (NaN, or -7 for integers), the
    # gradients must stay bitwise the same.
    scene = room_scene(3000, seed=4, ref_width=64)
    cam = pinhole_camera(64, 48)

    def grads():
        leaves = [t.detach().clone().requires_grad_(True)
                  for t in (scene.means, scene.log_radii, scene.logit_opacities, scene.colours)]
        out = rasterize(*leaves, cam, backend="numba")
        (out.colour.sum() + out.depth.sum() + out.silhouette.sum()).backward()
        return [t.grad.clone() for t in leaves]

    clean = grads()
    real_empty = np.empty

    def garbage_empty(*args, **kwargs):
        a = real_empty(*args, **kwargs)
        a.fill(np.nan if a.dtype.kind == "f" else -7)
        return a

    monkeypatch.setattr(np, "empty", garbage_empty)
    dirty = grads()
    for a, b in zip(clean, dirty):
        assert torch.equal(a, b)


_RENDER_AND_SAVE = """
import sys
import numpy as np, torch
from steps.raster import rasterize
from steps.raster.scenes import pinhole_camera, room_scene
sc = room_scene(3000, n_classes=3, seed=0, ref_width=64).parameters()
out = rasterize(sc.means, sc.log_radii, sc.logit_opacities, sc.colours, pinhole_camera(64, 48),
                sc.semantic_logits, backend="numba")
g = torch.Generator().manual_seed(1)
sum((t * torch.randn(t.shape, generator=g)).sum()
    for t in (out.colour, out.depth, out.silhouette, out.semantics)).backward()
np.savez(sys.argv[1], *[t.detach().numpy() for t in (
    out.colour, out.depth, out.silhouette, out.semantics, sc.means.grad, sc.log_radii.grad,
    sc.logit_opacities.grad, sc.colours.grad, sc.semantic_logits.grad)])
"""


def test_kernels_from_the_cache_equal_a_fresh_compile(tmp_path):
    # A first run compiles the kernels and writes Numba's cache, the next loads them from it: the
    # results must be bitwise the same (an auto-vectorised reduction once summed in a different
    # order in the two cases). Two subprocesses with a private, empty cache directory.
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba_cache"))
    root = Path(__file__).resolve().parents[1]
    runs = []
    for name in ("fresh", "cached"):
        out = tmp_path / f"{name}.npz"
        subprocess.run([sys.executable, "-c", _RENDER_AND_SAVE, str(out)], env=env, cwd=root,
                       check=True)
        runs.append(np.load(out))
    assert any((tmp_path / "numba_cache").rglob("*.nbc"))  # the second run had a cache to load
    for key in runs[0].files:
        assert np.array_equal(runs[0][key], runs[1][key]), key
