"""The PyTorch reference rasterizer against a naive per-pixel loop, projection formulas, gradcheck."""

import math

import pytest
import torch

from steps.raster import Camera, RasterSettings, rasterize
from steps.raster.projection import Splats, project
from steps.raster.reference import composite_reference
from steps.raster.scenes import pinhole_camera, random_scene
from tests.conftest import gradcheck_rasterizer


def naive_composite(splats: Splats, width: int, height: int, st: RasterSettings):
    """The definition, one pixel and one splat at a time, in float64 Python."""
    u, v = splats.means2d[:, 0].tolist(), splats.means2d[:, 1].tolist()
    r, o = splats.radii2d.tolist(), splats.opacities.tolist()
    z, f = splats.depths.tolist(), splats.features.tolist()
    order = sorted((i for i in range(len(z)) if z[i] > st.near and r[i] >= st.min_radius2d),
                   key=lambda i: (z[i], i))
    n_feat = splats.features.shape[1]
    image = torch.zeros(height, width, n_feat, dtype=torch.float64)
    trans = torch.ones(height, width, dtype=torch.float64)
    for py in range(height):
        for px in range(width):
            t, acc = 1.0, [0.0] * n_feat
            for i in order:
                d2 = (px + 0.5 - u[i]) ** 2 + (py + 0.5 - v[i]) ** 2
                if d2 > (st.cutoff_sigma * r[i]) ** 2:
                    continue
                a = min(st.alpha_max, o[i] * math.exp(-d2 / (2 * r[i] ** 2)))
                if a < st.alpha_min:
                    continue
                if t * (1 - a) < st.transmittance_min:
                    break
                for c in range(n_feat):
                    acc[c] += t * a * f[i][c]
                t *= 1 - a
            image[py, px] = torch.tensor(acc, dtype=torch.float64)
            trans[py, px] = t
    return image, trans


def _random_splats(n, width, height, seed, n_feat=5):
    g = torch.Generator().manual_seed(seed)
    d = torch.float64
    means2d = torch.rand(n, 2, generator=g, dtype=d) * torch.tensor([width + 8.0, height + 8.0],
                                                                    dtype=d) - 4.0
    radii = 0.2 + 4.0 * torch.rand(n, generator=g, dtype=d)
    opac = 0.02 + 0.97 * torch.rand(n, generator=g, dtype=d)
    depths = torch.rand(n, generator=g, dtype=d) * 4.0 - 0.5  # some behind the near plane
    depths[: n // 4] = torch.round(depths[: n // 4] * 2) / 2  # exact depth ties
    feats = torch.rand(n, n_feat, generator=g, dtype=d)
    return Splats(means2d, radii, opac, depths, feats)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_reference_matches_naive_loop(seed):
    st = RasterSettings()
    splats = _random_splats(40, 13, 11, seed)
    image, trans, n_pix, w_sum = composite_reference(splats, 13, 11, st, band_rows=4)
    ref_image, ref_trans = naive_composite(splats, 13, 11, st)
    torch.testing.assert_close(image, ref_image, rtol=1e-10, atol=1e-12)
    torch.testing.assert_close(trans, ref_trans, rtol=1e-10, atol=1e-12)
    assert n_pix.dtype == torch.int32 and (n_pix >= 0).all() and (w_sum >= 0).all()


def test_reference_opaque_stack_stops_early():
    # alpha ~ 0.945 everywhere: T after 3 layers ~ 1.5e-4, a 4th would push it below 1e-4.
    n = 6
    st = RasterSettings()
    splats = Splats(torch.full((n, 2), 4.0, dtype=torch.float64),
                    torch.full((n,), 50.0, dtype=torch.float64),
                    torch.full((n,), 0.95, dtype=torch.float64),
                    torch.arange(1.0, n + 1.0, dtype=torch.float64),
                    torch.eye(n, dtype=torch.float64))
    image, trans, n_pix, _ = composite_reference(splats, 8, 8, st)
    ref_image, ref_trans = naive_composite(splats, 8, 8, st)
    torch.testing.assert_close(image, ref_image)
    torch.testing.assert_close(trans, ref_trans)
    assert (image[..., 3:] == 0).all() and n_pix.tolist() == [64, 64, 64, 0, 0, 0]
    assert (trans > 1e-4).all() and (trans < 2e-4).all()


def test_projection_matches_paper_formulas():
    k = torch.tensor([[100.0, 0.0, 32.0], [0.0, 80.0, 24.0], [0.0, 0.0, 1.0]], dtype=torch.float64)
    e = torch.eye(4, dtype=torch.float64)
    e[:3, 3] = torch.tensor([0.1, -0.2, 0.5], dtype=torch.float64)
    cam = Camera(k, e, 64, 48)
    mu = torch.tensor([[0.3, 0.4, 2.0]], dtype=torch.float64)
    s = project(mu, torch.log(torch.tensor([0.05], dtype=torch.float64)),
                torch.tensor([0.0], dtype=torch.float64), torch.zeros(1, 3, dtype=torch.float64),
                torch.tensor([[1.0, 2.0]], dtype=torch.float64), cam, RasterSettings())
    p = mu[0] + e[:3, 3]  # camera point
    d = p[2]
    expected_uv = (k @ p / d)[:2]
    torch.testing.assert_close(s.means2d[0], expected_uv)
    torch.testing.assert_close(s.radii2d[0], 0.5 * (100.0 + 80.0) * 0.05 / d)
    torch.testing.assert_close(s.opacities[0], torch.tensor(0.5, dtype=torch.float64))
    torch.testing.assert_close(s.features[0, 3], d)  # depth channel
    torch.testing.assert_close(s.features[0, 4:], torch.softmax(torch.tensor([1.0, 2.0]), 0).double())


def test_opencv_axes_and_pixel_centres():
    cam = pinhole_camera(20, 10, dtype=torch.float64)  # principal point (10, 5) = a pixel corner
    f = cam.intrinsics[0, 0]
    # A tiny Gaussian right of and below the optical axis lands in pixel (15, 7): x right, y down.
    z = 2.0
    mu = torch.tensor([[(15.5 - 10) * z / f, (7.5 - 5) * z / f, z]], dtype=torch.float64)
    out = rasterize(mu, torch.log(torch.tensor([0.2 * z / f])).double(),
                    torch.tensor([5.0], dtype=torch.float64), torch.ones(1, 3, dtype=torch.float64),
                    cam, backend="reference")
    assert out.silhouette.argmax().item() == 7 * 20 + 15
    assert out.silhouette.max() > 0.99 * torch.sigmoid(torch.tensor(5.0)) - 1e-6
    torch.testing.assert_close(out.depth.max(), out.silhouette.max() * z)


def test_reference_empty_and_behind_camera():
    cam = pinhole_camera(16, 12)
    for means in (torch.zeros(0, 3), torch.tensor([[0.0, 0.0, -1.0], [0.0, 0.0, 0.005]])):
        n = means.shape[0]
        p = [means.clone().requires_grad_(), torch.zeros(n).requires_grad_(),
             torch.zeros(n).requires_grad_(), torch.ones(n, 3).requires_grad_()]
        out = rasterize(*p, cam, backend="reference")
        assert out.colour.shape == (12, 16, 3) and out.semantics.shape == (12, 16, 0)
        assert (out.colour == 0).all() and (out.silhouette == 0).all()
        (out.colour.sum() + out.depth.sum() + out.silhouette.sum()).backward()
        for t in p:
            assert t.grad is None or (t.grad == 0).all()


def test_reference_gradcheck_float64():
    assert gradcheck_rasterizer("reference", n_classes=3)


def test_auto_backend_falls_back_to_reference_for_camera_gradients():
    scene = random_scene(20, seed=1, width=16)
    cam = pinhole_camera(16, 12)
    pose = cam.world_to_camera.clone().requires_grad_()
    out = rasterize(scene.means, scene.log_radii, scene.logit_opacities, scene.colours,
                    Camera(cam.intrinsics, pose, 16, 12), backend="auto")
    assert out.backend == "reference"
    (out.colour.sum() + out.depth.sum()).backward()
    assert pose.grad is not None and torch.isfinite(pose.grad).all() and pose.grad.abs().sum() > 0


@pytest.mark.parametrize("backend", ["reference", "numba"])
@pytest.mark.parametrize("matrix, entry, value", [
    ("intrinsics", (1, 0), 0.3), ("intrinsics", (2, 0), 1e-3), ("intrinsics", (2, 1), -2.0),
    ("intrinsics", (2, 2), 2.0), ("world_to_camera", (3, 0), 0.5), ("world_to_camera", (3, 3), 2.0),
])
def test_camera_entries_the_kernels_do_not_read_are_refused(backend, matrix, entry, value):
    scene = random_scene(20, seed=0, width=16)
    cam = pinhole_camera(16, 12)
    mats = {"intrinsics": cam.intrinsics.clone(), "world_to_camera": cam.world_to_camera.clone()}
    mats[matrix][entry] = value
    bad = Camera(mats["intrinsics"], mats["world_to_camera"], 16, 12)
    with pytest.raises(ValueError, match=rf"camera\.{matrix}\[{entry[0]}, {entry[1]}\] is {value!r}"):
        rasterize(scene.means, scene.log_radii, scene.logit_opacities, scene.colours, bad, backend=backend)


def test_camera_check_names_the_batch_element_and_accepts_read_entries():
    scene = random_scene(20, seed=0, width=16)
    cam = pinhole_camera(16, 12)
    k = cam.intrinsics.clone()
    k[0, 1] = 0.7  # skew: read by every backend, so allowed
    ks = torch.stack([k, k.clone()])
    rasterize(scene.means, scene.log_radii, scene.logit_opacities, scene.colours, Camera(ks, cam.world_to_camera, 16, 12))
    ks[1, 1, 0] = 0.1
    with pytest.raises(ValueError, match=r"camera\.intrinsics\[1\]\[1, 0\] is 0\.1"):
        rasterize(scene.means, scene.log_radii, scene.logit_opacities, scene.colours, Camera(ks, cam.world_to_camera, 16, 12))
