"""Reference compositing in pure PyTorch: simple, differentiable by autograd, any device.

It is the oracle of the tests. The algorithm, per pixel p with centre (i + 0.5, j + 0.5):

1. Keep splats with z > near and r2d >= min_radius2d; sort them front to back by (z, index).
2. For each splat, alpha = min(alpha_max, o exp(-|p - mu2d|^2 / (2 r2d^2))); the splat is skipped
   at p if |p - mu2d| > cutoff_sigma r2d or alpha < alpha_min.
3. Walking the remaining splats front to back with T_1 = 1 and T_{i+1} = T_i (1 - alpha_i), a splat
   counts while T_{i+1} >= transmittance_min; the pixel stops at the first one that fails.
   Output: sum_i T_i alpha_i f_i for every feature channel, and the final transmittance.

Vectorised form: all (splat, pixel) pairs inside each splat's cutoff box are listed, row band by row
band to bound memory; pairs are ordered by (pixel, depth) with a stable sort; T_i is the exclusive
per-pixel cumulative product of (1 - alpha), computed as exp of a segmented cumulative sum of
log(1 - alpha) in float64 (alpha <= alpha_max < 1 keeps the logarithm finite).
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from .projection import Splats
from .types import RasterSettings


def visible_order(splats: Splats, settings: RasterSettings) -> Tensor:
    """Indices of the splats that can be drawn, sorted front to back by (depth, index)."""
    r = splats.radii2d
    ok = (splats.depths > settings.near) & (r >= settings.min_radius2d) & torch.isfinite(r)
    ok &= torch.isfinite(splats.means2d).all(dim=1) & (splats.opacities >= settings.alpha_min)
    idx = torch.nonzero(ok).flatten()
    order = torch.sort(splats.depths[idx], stable=True).indices
    return idx[order]


def composite_reference(
    splats: Splats,
    width: int,
    height: int,
    settings: RasterSettings,
    band_rows: int = 32,
) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """Composite splats; returns (features [H, W, F], transmittance [H, W], n_pixels [N] int32,
    weight_sum [N]). The last two are detached statistics."""
    device, dtype = splats.features.device, splats.features.dtype
    n, f = splats.features.shape
    order = visible_order(splats, settings)
    u = splats.means2d[order, 0]
    v = splats.means2d[order, 1]
    r = splats.radii2d[order]
    o = splats.opacities[order]
    feats = splats.features[order]
    reach = settings.cutoff_sigma * r.detach()
    # Pixel index ranges of the cutoff boxes (pixel centres at half-integers), clipped to the image.
    x0 = torch.ceil(u.detach() - reach - 0.5).clamp(0, width).long()
    x1 = torch.floor(u.detach() + reach - 0.5).clamp(-1, width - 1).long()
    y0 = torch.ceil(v.detach() - reach - 0.5).clamp(0, height).long()
    y1 = torch.floor(v.detach() + reach - 0.5).clamp(-1, height - 1).long()
    has_box = (x1 >= x0) & (y1 >= y0)

    out_rows: list[Tensor] = []
    log_t_rows: list[Tensor] = []
    n_pixels = torch.zeros(order.shape[0], dtype=torch.int32, device=device)
    weight_sum = torch.zeros(order.shape[0], dtype=dtype, device=device)
    for band_y0 in range(0, height, band_rows):
        band_y1 = min(band_y0 + band_rows, height) - 1
        sel = torch.nonzero(has_box & (y0 <= band_y1) & (y1 >= band_y0)).flatten()  # depth order
        by0 = y0[sel].clamp(min=band_y0)
        by1 = y1[sel].clamp(max=band_y1)
        bw = x1[sel] - x0[sel] + 1
        counts = bw * (by1 - by0 + 1)
        g = torch.repeat_interleave(torch.arange(sel.shape[0], device=device), counts)
        start = torch.cumsum(counts, 0) - counts
        local = torch.arange(g.shape[0], device=device) - start[g]
        px = x0[sel][g] + local % bw[g]
        py = by0[g] + local // bw[g]
        gs = sel[g]  # pair -> position in depth order

        dx = (px.to(dtype) + 0.5) - u[gs]
        dy = (py.to(dtype) + 0.5) - v[gs]
        d2 = dx * dx + dy * dy
        alpha = torch.clamp(o[gs] * torch.exp(-d2 / (2.0 * r[gs] * r[gs])), max=settings.alpha_max)
        keep = (d2 <= reach[gs] * reach[gs]) & (alpha >= settings.alpha_min)
        alpha, gs = alpha[keep], gs[keep]
        pix = ((py[keep] - band_y0) * width + px[keep])

        # Order pairs by pixel, keeping depth order inside a pixel (pairs are listed in depth order).
        perm = torch.sort(pix, stable=True).indices
        alpha, gs, pix = alpha[perm], gs[perm], pix[perm]
        log_keep = torch.log1p(-alpha.double())
        csum = torch.cumsum(log_keep, 0)
        first = torch.ones_like(pix, dtype=torch.bool)
        first[1:] = pix[1:] != pix[:-1]
        seg = torch.cumsum(first.long(), 0) - 1
        seg_base = (csum - log_keep)[first]  # cumulative sum before each pixel's first pair
        log_t_after = csum - seg_base[seg]  # log T_{i+1}
        log_t_before = log_t_after - log_keep  # log T_i
        counted = log_t_after >= math.log(settings.transmittance_min)
        weight = (alpha * torch.exp(log_t_before).to(dtype)) * counted

        band_pixels = (band_y1 - band_y0 + 1) * width
        out = torch.zeros(band_pixels, f, dtype=dtype, device=device)
        out = out.index_add(0, pix, weight[:, None] * feats[gs])
        log_t = torch.zeros(band_pixels, dtype=torch.float64, device=device)
        log_t = log_t.index_add(0, pix, log_keep * counted)
        out_rows.append(out.reshape(-1, width, f))
        log_t_rows.append(log_t.reshape(-1, width))

        w_det = weight.detach()
        n_pixels.index_add_(0, gs, (w_det > 0).to(torch.int32))
        weight_sum.index_add_(0, gs, w_det)

    image = torch.cat(out_rows, 0) if out_rows else torch.zeros(0, width, f, dtype=dtype, device=device)
    transmittance = torch.exp(torch.cat(log_t_rows, 0)).to(dtype) if log_t_rows else image[..., 0]
    n_full = torch.zeros(n, dtype=torch.int32, device=device)
    n_full[order] = n_pixels
    w_full = torch.zeros(n, dtype=dtype, device=device)
    w_full[order] = weight_sum
    return image, transmittance, n_full, w_full
