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
