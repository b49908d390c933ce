"""The CUDA path (gsplat, or the reference on the GPU) against the CPU reference."""

import pytest
import torch

from steps.raster import RasterSettings, rasterize, resolve_backend
from steps.raster.scenes import pinhole_camera, random_scene

requires_cuda = pytest.mark.skipif(not torch.cuda.is_available(),
                                   reason="CUDA is absent: no GPU on this machine")


def _render(scene, cam, backend, settings, device):
    p = [t.detach().to(device).requires_grad_() for t in
         (scene.means, scene.log_radii, scene.logit_opacities, scene.colours, scene.semantic_logits)]
    cam_d = type(cam)(cam.intrinsics.to(device), cam.world_to_camera.to(device), cam.width,
                      cam.height)
    out = rasterize(*p[:4], cam_d, p[4], settings, backend=backend)
    g = torch.Generator().manual_seed(0)
    loss = sum((t * torch.randn(t.shape, generator=g).to(device)).sum() for t in
               (out.colour, out.depth, out.silhouette, out.semantics))
    loss.backward()
    return out, [t.grad.cpu() for t in p]


def test_auto_backend_selection():
    assert resolve_backend("auto", torch.device("cpu")) == "numba"
    assert resolve_backend("auto", torch.device("cuda")) == "cuda"
    with pytest.raises(ValueError):
        resolve_backend("cuda", torch.device("cpu"))


@requires_cuda
@pytest.mark.parametrize("impl", ["reference", "gsplat"])
def test_cuda_matches_cpu_reference(impl):
    if impl == "gsplat":
        from steps.raster.cuda import gsplat_usable

        if not gsplat_usable():
            pytest.skip("gsplat is not installed or its CUDA extension does not build here")
    # Opacities below 0.35 keep gsplat's two fixed constants (alpha <= 0.999, no 3-sigma cut-off)
    # from mattering: outside 3 sigma alpha < 1/255 anyway, and nothing reaches the clamp.
    scene = random_scene(500, n_classes=3, seed=0, width=64)
    scene = type(scene)(scene.means, scene.log_radii, torch.logit(torch.sigmoid(
        scene.logit_opacities) * 0.34), scene.colours, scene.semantic_logits)
    cam = pinhole_camera(64, 48)
    settings = RasterSettings(cuda_impl=impl)
    ref, ref_grads = _render(scene, cam, "reference", settings, "cpu")
    out, grads = _render(scene, cam, "cuda", settings, "cuda")
    assert out.backend == f"cuda-{impl}"
    for a, b in ((out.colour, ref.colour), (out.depth, ref.depth),
                 (out.silhouette, ref.silhouette), (out.semantics, ref.semantics)):
        torch.testing.assert_close(a.detach().cpu(), b.detach(), rtol=1e-4, atol=1e-5)
    for a, b in zip(grads, ref_grads):
        torch.testing.assert_close(a, b, rtol=1e-3, atol=1e-4)
    if impl == "reference":
        assert torch.equal(out.stats.n_pixels.cpu(), ref.stats.n_pixels)


def test_auto_cuda_impl_is_the_reference_model(monkeypatch):
    """cuda_impl "auto" composites with the reference (never gsplat, whose alpha clamp and missing
    cut-off are a different model); composite_cuda runs on any device, so this runs on the CPU."""
    from steps.raster import cuda
    from steps.raster.projection import project
    from steps.raster.reference import composite_reference

    monkeypatch.setattr(cuda, "gsplat_usable", lambda: True)  # even where gsplat would run
    monkeypatch.setattr(cuda, "_composite_gsplat", lambda *a: pytest.fail("auto must not call gsplat"))
    scene = random_scene(200, n_classes=2, seed=1, width=32)
    cam = pinhole_camera(32, 24)
    settings = RasterSettings()
    splats = project(scene.means, scene.log_radii, scene.logit_opacities, scene.colours, scene.semantic_logits,
                     cam, settings)
    image, trans, n_pixels, weight_sum, used = cuda.composite_cuda(splats, cam.width, cam.height, settings)
    ref_image, ref_trans, ref_n, ref_w = composite_reference(splats, cam.width, cam.height, settings)
    assert used == "cuda-reference"
    assert torch.equal(image, ref_image) and torch.equal(trans, ref_trans) and torch.equal(n_pixels, ref_n)


def test_gsplat_on_request_fails_clearly_where_it_cannot_run(monkeypatch):
    from steps.raster import cuda
    from steps.raster.projection import project

    monkeypatch.setattr(cuda, "gsplat_usable", lambda: False)
    scene = random_scene(10, seed=2, width=16)
    cam = pinhole_camera(16, 12)
    splats = project(scene.means, scene.log_radii, scene.logit_opacities, scene.colours, None, cam, RasterSettings())
    with pytest.raises(RuntimeError, match="cuda_impl 'gsplat'"):
        cuda.composite_cuda(splats, 16, 12, RasterSettings(cuda_impl="gsplat"))


@requires_cuda
def test_default_cuda_path_renders_the_cpu_model_with_opaque_splats():
    """The default CUDA path (backend "cuda", cuda_impl "auto") against the CPU reference and the Numba
    kernels on a scene with opacities up to 1, where gsplat's 0.999 clamp and missing 3-sigma cut-off
    would differ: every output and gradient agrees to float rounding."""
    scene = random_scene(800, n_classes=3, seed=3, width=64)
    scene = type(scene)(scene.means, scene.log_radii, scene.logit_opacities + 4.0, scene.colours,
                        scene.semantic_logits)  # opacities mostly above 0.9
    cam = pinhole_camera(64, 48)
    settings = RasterSettings()
    ref, ref_grads = _render(scene, cam, "reference", settings, "cpu")
    fast, fast_grads = _render(scene, cam, "numba", settings, "cpu")
    out, grads = _render(scene, cam, "auto", settings, "cuda")
    assert out.backend == "cuda-reference"
    for a, b, c in ((out.colour, ref.colour, fast.colour), (out.depth, ref.depth, fast.depth),
                    (out.silhouette, ref.silhouette, fast.silhouette), (out.semantics, ref.semantics, fast.semantics)):
        torch.testing.assert_close(a.detach().cpu(), b.detach(), rtol=1e-4, atol=1e-5)
        torch.testing.assert_close(a.detach().cpu(), c.detach(), rtol=1e-4, atol=1e-5)
    for a, b in zip(grads, ref_grads):
        torch.testing.assert_close(a, b, rtol=1e-3, atol=1e-4)
    torch.testing.assert_close(out.stats.weight_sum.cpu(), ref.stats.weight_sum, rtol=1e-4, atol=1e-5)
