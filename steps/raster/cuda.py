"""CUDA compositing: the reference on the GPU (the default), or gsplat's tile rasterizer on request.

``RasterSettings.cuda_impl`` picks one. ``"auto"`` (the default) and ``"reference"`` run the PyTorch
reference on the GPU: the same model as the CPU backends (alpha clamped at ``alpha_max``, the
``cutoff_sigma`` cut-off), so a map fitted on a GPU is the map the CPU would fit, to float rounding.

``"gsplat"`` (opt-in only, never chosen by ``"auto"``) uses gsplat's ``isect_tiles`` /
``rasterize_to_pixels`` when gsplat imports and its CUDA extension runs (gsplat 1.5 compiles it just
in time on first use, which needs the CUDA toolkit). It receives the splats of
:mod:`steps.raster.projection` (the paper's projection, not gsplat's EWA projection): conic =
(1 / r2d^2, 0, 1 / r2d^2), features = colour, depth, class probabilities, tile radius = the cutoff
reach. Its kernel renders a different model in two fixed constants that cannot be set from outside:
alpha is clamped to 0.999 rather than ``alpha_max`` (pixels where o G > 0.99 differ) and there is
no per-pixel cutoff at ``cutoff_sigma`` (splats add alpha <= o exp(-cutoff^2 / 2) just outside it
when o exp(-cutoff^2 / 2) >= alpha_min, i.e. o >= 0.35 with the defaults). Its statistics
(n_pixels, weight_sum) come from a no-grad pass of the reference when asked for.
"""

from __future__ import annotations

import functools
import math

import torch
from torch import Tensor

from .projection import Splats
from .reference import composite_reference
from .types import RasterSettings

GSPLAT_TILE = 16  # pixels


@functools.lru_cache(maxsize=1)
def gsplat_usable() -> bool:
    """True when gsplat imports and renders one splat on the current CUDA device."""
    if not torch.cuda.is_available():
        return False
    try:
        dev = torch.device("cuda")
        s = Splats(torch.tensor([[4.0, 4.0]], device=dev), torch.tensor([1.0], device=dev),
                   torch.tensor([0.5], device=dev), torch.tensor([1.0], device=dev),
                   torch.ones(1, 4, device=dev))
        _composite_gsplat(s, 8, 8, RasterSettings())
        return True
    except Exception:  # ImportError, a failed JIT build, a missing kernel: use the reference
        return False


def composite_cuda(splats: Splats, width: int, height: int, settings: RasterSettings
                   ) -> tuple[Tensor, Tensor, Tensor | None, Tensor | None, str]:
    """Composite on CUDA; returns (features, transmittance, n_pixels, weight_sum, impl name)."""
    impl = settings.cuda_impl
    if impl in ("auto", "reference"):  # the CPU backends' model (gsplat's differs: module docstring)
        return (*composite_reference(splats, width, height, settings), "cuda-reference")
    if impl != "gsplat":
        raise ValueError(f"unknown cuda_impl {settings.cuda_impl!r} (auto, reference or gsplat)")
    if not gsplat_usable():
        raise RuntimeError("cuda_impl 'gsplat' was asked for, but gsplat does not import or its CUDA extension "
                           "does not run here (use cuda_impl 'auto': the reference on the GPU)")
    image, trans = _composite_gsplat(splats, width, height, settings)
    n_pixels = weight_sum = None
    if settings.with_stats:
        with torch.no_grad():
            _, _, n_pixels, weight_sum = composite_reference(splats, width, height, settings)
    return image, trans, n_pixels, weight_sum, "cuda-gsplat"


def _composite_gsplat(splats: Splats, width: int, height: int, settings: RasterSettings
                      ) -> tuple[Tensor, Tensor]:
    from gsplat import isect_offset_encode, isect_tiles, rasterize_to_pixels

    r = splats.radii2d
    o = splats.opacities
    ok = (splats.depths > settings.near) & (r >= settings.min_radius2d) & torch.isfinite(r)
    ok &= torch.isfinite(splats.means2d).all(dim=1) & (o >= settings.alpha_min)
    r_safe = torch.where(ok, r, torch.ones_like(r))
    k2 = torch.clamp(2.0 * torch.log(o.detach().clamp_min(settings.alpha_min) / settings.alpha_min),
                     max=settings.cutoff_sigma ** 2)
    reach = torch.ceil(r_safe.detach() * torch.sqrt(k2)).clamp(max=float(2 * max(width, height)))
    tile_radii = torch.where(ok, reach, torch.zeros_like(reach)).int()
    tile_radii = torch.stack([tile_radii, tile_radii], dim=-1)  # [N, 2]
    inv_var = 1.0 / (r_safe * r_safe)
    conics = torch.stack([inv_var, torch.zeros_like(inv_var), inv_var], dim=-1)  # [N, 3]
    depths = torch.where(ok, splats.depths, torch.full_like(splats.depths, math.inf))
    tiles_x = -(-width // GSPLAT_TILE)
    tiles_y = -(-height // GSPLAT_TILE)
    _, isect_ids, flatten_ids = isect_tiles(splats.means2d[None].contiguous(), tile_radii[None],
                                            depths[None].contiguous(), GSPLAT_TILE, tiles_x, tiles_y)
    offsets = isect_offset_encode(isect_ids, 1, tiles_x, tiles_y)
    colours, alphas = rasterize_to_pixels(
        splats.means2d[None].contiguous(), conics[None].contiguous(),
        splats.features[None].contiguous(), torch.where(ok, o, torch.zeros_like(o))[None].contiguous(),
        width, height, GSPLAT_TILE, offsets, flatten_ids)
    return colours[0], 1.0 - alphas[0, ..., 0]
