"""Autograd glue between PyTorch and the Numba kernels (CPU, float32 or float64)."""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import torch
from torch import Tensor

from . import numba_kernels as nk
from .projection import Splats
from .types import RasterSettings


@dataclass
class _Plan:
    """Everything the backward needs from the forward (all NumPy, O(splats + entries + pixels))."""

    order: np.ndarray  # [M] int, input index of the m-th splat front to back
    tab: np.ndarray  # [M, N_TAB] per-splat table in that order
    feats: np.ndarray  # [M, F] features in that order (empty unless there are semantic channels)
    tile_start: np.ndarray  # [T + 1]
    entry_splat: np.ndarray  # [E] int32
    splat_start: np.ndarray  # [M + 1]
    splat_entries: np.ndarray  # [E]
    tile_order: np.ndarray  # [T]
    n_tiles_x: int
    n_feat: int
    out_trans: np.ndarray  # [H, W]
    out_last: np.ndarray  # [H, W] int32


def _numpy(t: Tensor, dtype: torch.dtype) -> np.ndarray:
    return t.detach().to(dtype).contiguous().numpy()


def _plan(splats: Splats, width: int, height: int, settings: RasterSettings) -> _Plan:
    dtype = splats.features.dtype
    means2d = _numpy(splats.means2d, dtype)
    radii2d = _numpy(splats.radii2d, dtype)
    opacities = _numpy(splats.opacities, dtype)
    depths = _numpy(splats.depths, dtype)
    feats = _numpy(splats.features, dtype)
    n, n_feat = feats.shape
    np_dtype = feats.dtype.type
    tab = np.empty((n, nk.N_TAB), feats.dtype)
    boxes = np.empty((n, 4), np.int32)
    visible = np.empty(n, np.bool_)
    if n > 0:
        nk.cull_and_box(means2d, radii2d, opacities, depths, feats, width, height,
                        np_dtype(settings.near), np_dtype(settings.cutoff_sigma),
                        np_dtype(settings.alpha_min), np_dtype(settings.min_radius2d),
                        tab, boxes, visible)
    vis = np.flatnonzero(visible)
    if feats.dtype == np.float32:
        # Positive float32 depths order like their bit patterns; ties keep the input order.
        order = vis[nk.radix_argsort(np.ascontiguousarray(depths[vis]).view(np.uint32))]
    else:
        order = vis[np.argsort(depths[vis], kind="stable")]
    n_tiles_x = -(-width // nk.TILE_W)
    n_tiles_y = -(-height // nk.TILE_H)
    threads = max(numba.get_num_threads(), 1)
    tab_s, boxes_s, feats_s = nk.gather_sorted(order, tab, boxes, feats, n_feat > nk.N_BASE)
    tile_start, entry_splat, splat_start, splat_entries = nk.bin_tiles(boxes_s, n_tiles_x,
                                                                       n_tiles_y, 4 * threads)
    tile_order = nk.interleaved_tiles(n_tiles_x * n_tiles_y, threads)
    return _Plan(order, tab_s, feats_s, tile_start, entry_splat, splat_start, splat_entries,
                 tile_order, n_tiles_x, n_feat, np.empty((height, width), feats.dtype),
                 np.empty((height, width), np.int32))


def composite_numba(splats: Splats, width: int, height: int, settings: RasterSettings
                    ) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """Same contract as :func:`steps.raster.reference.composite_reference`, on Numba kernels."""
    return _NumbaComposite.apply(splats.means2d, splats.radii2d, splats.opacities, splats.depths,
                                 splats.features, width, height, settings)


class _NumbaComposite(torch.autograd.Function):
    @staticmethod
    def forward(ctx, means2d, radii2d, opacities, depths, features, width, height, settings):
        plan = _plan(Splats(means2d, radii2d, opacities, depths, features), width, height,
                     settings)
        np_dtype = plan.tab.dtype
        dt = np_dtype.type
        n, n_feat = features.shape
        out_feat = np.zeros((height, width, n_feat), np_dtype)
        n_entries = plan.entry_splat.shape[0]
        entry_hits = np.zeros(n_entries, np.int32)
        entry_wsum = np.zeros(n_entries, np_dtype)
        nk.forward_tiles(plan.tab, plan.feats, plan.tile_start, plan.entry_splat, plan.tile_order,
                         width, height, plan.n_tiles_x, dt(settings.alpha_max),
                         dt(settings.alpha_min), dt(settings.transmittance_min), out_feat,
                         plan.out_trans, plan.out_last, entry_hits, entry_wsum)
        hits = np.zeros(n, np.int32)
        wsum = np.zeros(n, np_dtype)
        nk.reduce_stats(entry_hits, entry_wsum, plan.splat_start, plan.splat_entries, plan.order,
                        hits, wsum)
        ctx.plan = plan
        ctx.entry_hits = entry_hits
        ctx.settings = settings
        ctx.shape = (n, n_feat, width, height)
        ctx.device = features.device
        hits_t = torch.from_numpy(hits)
        wsum_t = torch.from_numpy(wsum)
        ctx.mark_non_differentiable(hits_t, wsum_t)
        return (torch.from_numpy(out_feat), torch.from_numpy(plan.out_trans.copy()), hits_t,
                wsum_t)

    @staticmethod
    def backward(ctx, grad_feat, grad_trans, _grad_hits, _grad_wsum):
        plan: _Plan = ctx.plan
        settings: RasterSettings = ctx.settings
        n, n_feat, width, height = ctx.shape
        np_dtype = plan.tab.dtype
        dt = np_dtype.type
        if grad_feat is None:
            gf = np.zeros((height, width, n_feat), np_dtype)
        else:
            gf = np.ascontiguousarray(grad_feat.detach().numpy(), dtype=np_dtype)
        if grad_trans is None:
            gt = np.zeros((height, width), np_dtype)
        else:
            gt = np.ascontiguousarray(grad_trans.detach().numpy(), dtype=np_dtype)
        n_entries = plan.entry_splat.shape[0]
        entry_grads = np.empty((n_entries, nk.N_GEOM_GRADS + n_feat), np_dtype)  # all written
        nk.backward_tiles(plan.tab, plan.feats, plan.tile_start, plan.entry_splat,
                          plan.tile_order, width, height, plan.n_tiles_x, dt(settings.alpha_max),
                          dt(settings.alpha_min), plan.out_trans, plan.out_last, ctx.entry_hits,
                          gf, gt, entry_grads)
        full = np.zeros((n, nk.N_GEOM_GRADS + n_feat), np_dtype)  # culled splats keep 0
        nk.sum_entries(entry_grads, plan.splat_start, plan.splat_entries, plan.order, full)
        g = torch.from_numpy(full)
        need = ctx.needs_input_grad
        g_means = g[:, 0:2] if need[0] else None
        g_radii = g[:, 2] if need[1] else None
        g_opac = g[:, 3] if need[2] else None
        g_feats = g[:, nk.N_GEOM_GRADS:] if need[4] else None
        return g_means, g_radii, g_opac, None, g_feats, None, None, None
