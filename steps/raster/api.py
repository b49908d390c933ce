"""The one public entry point, :func:`rasterize`, and small helpers on its output."""

from __future__ import annotations

import torch
from torch import Tensor

from .projection import COLOUR_SLICE, DEPTH_CHANNEL, SEMANTIC_START, project
from .reference import composite_reference
from .types import Backend, Camera, GaussianStats, RasterSettings, RenderOutput


def resolve_backend(backend: Backend, device: torch.device) -> str:
    """The backend that ``backend`` names for tensors on ``device``."""
    if backend == "auto":
        if device.type == "cuda":
            return "cuda"
        return "numba" if device.type == "cpu" and _numba_available() else "reference"
    if backend == "numba" and device.type != "cpu":
        raise ValueError("the numba backend runs on CPU tensors only")
    if backend == "cuda" and device.type != "cuda":
        raise ValueError("the cuda backend needs CUDA tensors")
    if backend not in ("reference", "numba", "cuda"):
        raise ValueError(f"unknown backend {backend!r}")
    return backend


def _numba_available() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover - numba is a project dependency
        return False
    return True


def _render_one(means: Tensor, log_radii: Tensor, logit_opacities: Tensor, colours: Tensor,
                semantic_logits: Tensor | None, camera: Camera, settings: RasterSettings,
                backend: str) -> tuple[Tensor, Tensor, Tensor, Tensor, Tensor | None,
                                       Tensor | None, Tensor, str]:
    """(colour [H, W, 3], depth [H, W], silhouette [H, W], semantics [H, W, C], n_pixels,
    weight_sum, radii2d of the splats that drew something (0 elsewhere), backend used)."""
    if backend == "numba":
        from .numba.backend import rasterize_numba

        return (*rasterize_numba(means, log_radii, logit_opacities, colours, semantic_logits,
                                 camera, settings), "numba")
    splats = project(means, log_radii, logit_opacities, colours, semantic_logits, camera, settings)
    if backend == "cuda":
        from .cuda import composite_cuda

        image, trans, n_pixels, weight_sum, used = composite_cuda(splats, camera.width,
                                                                  camera.height, settings)
    else:
        image, trans, n_pixels, weight_sum = composite_reference(splats, camera.width,
                                                                 camera.height, settings)
        used = "reference"
    radii2d = splats.radii2d.detach()
    if n_pixels is not None:
        radii2d = torch.where(n_pixels > 0, radii2d, torch.zeros_like(radii2d))
    return (image[..., COLOUR_SLICE], image[..., DEPTH_CHANNEL], 1.0 - trans,
            image[..., SEMANTIC_START:], n_pixels, weight_sum, radii2d, used)


def _validate(means: Tensor, log_radii: Tensor, logit_opacities: Tensor, colours: Tensor,
              semantic_logits: Tensor | None, camera: Camera, settings: RasterSettings) -> None:
    n = means.shape[0]
    if means.shape != (n, 3):
        raise ValueError(f"means must be [N, 3], got {tuple(means.shape)}")
    for name, t in (("log_radii", log_radii), ("logit_opacities", logit_opacities)):
        if t.numel() != n or t.dim() > 2:
            raise ValueError(f"{name} must be [N] or [N, 1], got {tuple(t.shape)}")
    if colours.shape != (n, 3):
        raise ValueError(f"colours must be [N, 3], got {tuple(colours.shape)}")
    if semantic_logits is not None and (semantic_logits.dim() != 2 or semantic_logits.shape[0] != n):
        raise ValueError(f"semantic_logits must be [N, C], got {tuple(semantic_logits.shape)}")
    if camera.width <= 0 or camera.height <= 0:
        raise ValueError("image width and height must be positive")
    if settings.near < 0:
        raise ValueError("settings.near must be >= 0")
    _check_camera_matrices(camera)


# Entries of K and of world_to_camera that no backend reads, with the value each one assumes. The
# projection reads K[0, 0], K[0, 1] (skew), K[0, 2], K[1, 1], K[1, 2] and the top three rows of
# world_to_camera; any other value there (beyond float noise, UNREAD_TOLERANCE) would be silently
# ignored, so it is refused instead.
UNREAD_INTRINSICS = {(1, 0): 0.0, (2, 0): 0.0, (2, 1): 0.0, (2, 2): 1.0}
UNREAD_EXTRINSICS = {(3, 0): 0.0, (3, 1): 0.0, (3, 2): 0.0, (3, 3): 1.0}
UNREAD_TOLERANCE = 1e-6  # absolute: the rounding of an inverted pose matrix passes, a real value does not


def _check_camera_matrices(camera: Camera) -> None:
    """Refuse a camera whose matrices hold values the kernels do not read (naming the entry)."""
    for name, matrix, shape, unread in (("intrinsics", camera.intrinsics, (3, 3), UNREAD_INTRINSICS),
                                        ("world_to_camera", camera.world_to_camera, (4, 4), UNREAD_EXTRINSICS)):
        if tuple(matrix.shape[-2:]) != shape or matrix.dim() not in (2, 3):
            raise ValueError(f"camera.{name} must be {list(shape)} or [B, {shape[0]}, {shape[1]}], got {tuple(matrix.shape)}")
        m = matrix.detach().reshape(-1, *shape).cpu()
        for (i, j), expected in unread.items():
            bad = torch.nonzero(~((m[:, i, j] - expected).abs() <= UNREAD_TOLERANCE)).flatten()
            if bad.numel():
                b = int(bad[0])
                where = f"camera.{name}[{b}][{i}, {j}]" if matrix.dim() == 3 else f"camera.{name}[{i}, {j}]"
                raise ValueError(
                    f"{where} is {float(m[b, i, j])!r}, but the rasterizer does not read that entry (it assumes "
                    f"{expected:g}): it reads K[0, 0], K[0, 1], K[0, 2], K[1, 1], K[1, 2] of the intrinsics and the "
                    "top three rows of world_to_camera; normalise the matrix (K / K[2, 2]) or use a camera it can draw")


def rasterize(
    means: Tensor,  # [N, 3], world frame, metres
    log_radii: Tensor,  # [N] or [N, 1]; radius = exp(log_radii), metres
    logit_opacities: Tensor,  # [N] or [N, 1]; opacity = sigmoid(logit_opacities)
    colours: Tensor,  # [N, 3]; used as given (no activation)
    camera: Camera,  # OpenCV axes; [3, 3] / [4, 4] or batched [B, 3, 3] / [B, 4, 4]
    semantic_logits: Tensor | None = None,  # [N, C]; composited as softmax probabilities
    settings: RasterSettings = RasterSettings(),
    backend: Backend = "auto",
) -> RenderOutput:
    """Render colour, depth, silhouette and semantics of isotropic Gaussians, differentiably.

    Gradients flow to ``means``, ``log_radii``, ``logit_opacities``, ``colours`` and
    ``semantic_logits`` (and, on the reference backend, to the camera). ``backend="auto"`` takes
    the CUDA path for CUDA tensors, the Numba kernels on the CPU (the reference if Numba is
    missing, the camera requires gradients or the dtype is not float32/float64). All backends
    agree to float rounding.
    """
    _validate(means, log_radii, logit_opacities, colours, semantic_logits, camera, settings)
    name = resolve_backend(backend, means.device)
    if backend == "auto" and name == "numba" and (
            camera.intrinsics.requires_grad or camera.world_to_camera.requires_grad
            or means.dtype not in (torch.float32, torch.float64)):
        name = "reference"  # camera gradients and other dtypes: only the reference has them
    outs = []
    for b in range(camera.batch_size):
        cam = camera.view(b)
        colour, depth, silhouette, semantics, n_pixels, weight_sum, radii2d, used = _render_one(
            means, log_radii, logit_opacities, colours, semantic_logits, cam, settings, name)
        stats = None
        if settings.with_stats:
            stats = GaussianStats(radii2d, n_pixels, weight_sum)
        outs.append(RenderOutput(colour=colour, depth=depth, silhouette=silhouette,
                                 semantics=semantics, stats=stats, backend=used))
    if not camera.batched:
        return outs[0]
    return RenderOutput(
        colour=torch.stack([o.colour for o in outs]),
        depth=torch.stack([o.depth for o in outs]),
        silhouette=torch.stack([o.silhouette for o in outs]),
        semantics=torch.stack([o.semantics for o in outs]),
        stats=None if not settings.with_stats else GaussianStats(
            torch.stack([o.stats.radii2d for o in outs]),
            torch.stack([o.stats.n_pixels for o in outs]),
            torch.stack([o.stats.weight_sum for o in outs])),
        backend=outs[0].backend,
    )


def label_image(semantics: Tensor, silhouette: Tensor, min_silhouette: float = 0.5,
                background: int = -1) -> Tensor:
    """Argmax class per pixel ([..., H, W] int64), ``background`` where silhouette < threshold
    or there are no classes."""
    if semantics.shape[-1] == 0:
        return torch.full(silhouette.shape, background, dtype=torch.long, device=silhouette.device)
    labels = semantics.argmax(dim=-1)
    return torch.where(silhouette >= min_silhouette, labels, torch.full_like(labels, background))


def scalar_label_image(semantics: Tensor) -> Tensor:
    """The paper's rendering sum_i T_i a_i l_i of scalar labels, for one-hot class probabilities:
    sum_c c * semantics[..., c] ([..., H, W])."""
    c = torch.arange(semantics.shape[-1], dtype=semantics.dtype, device=semantics.device)
    return semantics @ c
