"""Autograd glue between PyTorch and the Numba kernels (CPU, float32 or float64).

The whole render is one autograd function: the activations (exp, sigmoid, the class softmax),
projection, culling, sorting, binning and compositing run in Numba, and so does the backward,
down to the raw parameters (means, log radii, logit opacities, colours, semantic logits). The
camera is not differentiated on this backend.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import numba
import numpy as np
import torch
from torch import Tensor

from ..memory import keep_freed_memory
from ..types import Camera, RasterSettings
from .backward import backward_tiles
from .binning import bin_tiles, interleaved_tiles
from .common import N_BASE, N_GEOM_GRADS, N_TAB, TILE_H, TILE_W, n_project_chunks
from .forward import forward_tiles
from .projection import project_and_cull
from .sums import splat_gradients, sum_stats


@dataclass
class _Plan:
    """Everything the backward needs from the forward (all NumPy, O(splats + entries + pixels))."""

    tab: np.ndarray  # [N, N_TAB] per-splat table (rows of culled splats are never read)
    probs: np.ndarray  # [N, C] class probabilities softmax(semantic logits), C >= 0
    tile_start: np.ndarray  # [T + 1]
    entry_splat: np.ndarray  # [E] int32, sorted front to back inside each tile
    splat_start: np.ndarray  # [N + 1]
    slot_splat: np.ndarray  # [E] int32, the splat of each slot (splat-major order)
    entry_slot: np.ndarray  # [E], position of each entry in splat-major order
    tile_order: np.ndarray  # [T]
    n_tiles_x: int
    radii2d: np.ndarray  # [N] projected radii
    opacities: np.ndarray  # [N] sigmoid(logits), as the kernels computed them


_PHASES: list[dict[str, float]] = []  # innermost active phase_times() dict last


@contextmanager
def phase_times() -> Iterator[dict[str, float]]:
    """Inside the block, add the wall-clock seconds of every Numba stage of every render (project,
    bin, forward, stats, backward, gradients) to the yielded dict: where the time of
    a render goes (``bench/bench_raster.py --phases``)."""
    times: dict[str, float] = {}
    _PHASES.append(times)
    try:
        yield times
    finally:
        _PHASES.remove(times)


def _lap(phase: str, since: float) -> float:
    """Add the time since ``since`` to ``phase`` while timing; returns the current time."""
    now = time.perf_counter()
    if _PHASES:
        _PHASES[-1][phase] = _PHASES[-1].get(phase, 0.0) + now - since
    return now


def _threads() -> int:
    return max(numba.get_num_threads(), 1)


def _numpy(t: Tensor, dtype: torch.dtype) -> np.ndarray:
    return t.detach().to(dtype).contiguous().numpy()


def camera_vector(camera: Camera, dtype: torch.dtype) -> np.ndarray:
    """[N_CAM]: K00, K01, K02, K11, K12 and the top three rows of world_to_camera."""
    k = camera.intrinsics.detach().to(dtype)
    e = camera.world_to_camera.detach().to(dtype)
    return torch.cat([k[0, :3], k[1, 1:3], e[:3, :].reshape(-1)]).contiguous().numpy()


@dataclass
class Projection:
    """What :func:`project_splats` computes, for the binning and the tile kernels."""

    tab: np.ndarray  # [N, N_TAB] per-splat table
    boxes: np.ndarray  # [N, 4] int32 pixel boxes x0, x1, y0, y1 (inclusive)
    visible: np.ndarray  # [N] bool
    depths: np.ndarray  # [N] camera z
    radii2d: np.ndarray  # [N] projected radii, pixels
    opacities: np.ndarray  # [N] sigmoid(logits)
    probs: np.ndarray  # [N, C] softmax(semantic logits)
    counts: np.ndarray  # [chunks, tiles] int64 entries per projection chunk and tile
    chunk_entries: np.ndarray  # [chunks + 1] int64 entries per chunk, from index 1 on
    n_tiles_x: int
    n_tiles_y: int

    def depth_keys(self) -> np.ndarray:
        """Unsigned keys that order like the depths: visible depths are > near >= 0, so their
        bit patterns do."""
        return self.depths.view(np.uint32 if self.depths.dtype == np.float32 else np.uint64)


def project_splats(means: np.ndarray, log_radii: np.ndarray, logits: np.ndarray,
                   colours: np.ndarray, semantic_logits: np.ndarray, cam: np.ndarray, width: int,
                   height: int, settings: RasterSettings) -> Projection:
    """The activations, projection, culling, boxes and per-tile entry counts of every splat
    (arrays of one dtype: means [N, 3], log radii [N], opacity logits [N], colours [N, 3],
    semantic logits [N, C], C >= 0)."""
    n = means.shape[0]
    n_sem = semantic_logits.shape[1]
    dt = means.dtype.type
    n_tiles_x = -(-width // TILE_W)
    n_tiles_y = -(-height // TILE_H)
    n_chunks = n_project_chunks(n)
    p = Projection(np.empty((n, N_TAB), means.dtype), np.empty((n, 4), np.int32),
                   np.zeros(n, np.bool_), np.empty(n, means.dtype), np.zeros(n, means.dtype),
                   np.empty(n, means.dtype), np.empty((n, n_sem), means.dtype),
                   np.empty((n_chunks, n_tiles_x * n_tiles_y), np.int64),
                   np.empty(n_chunks + 1, np.int64), n_tiles_x, n_tiles_y)
    if n > 0:
        project_and_cull(means, log_radii, logits, colours, semantic_logits, cam, width,
                         height, dt(settings.near), dt(settings.cutoff_sigma),
                         dt(settings.alpha_min), dt(settings.min_radius2d), p.tab, p.boxes,
                         p.visible, p.depths, p.radii2d, p.opacities, p.probs, n_tiles_x,
                         n_tiles_y, p.counts, p.chunk_entries)
    return p


def build_plan(means: np.ndarray, log_radii: np.ndarray, logits: np.ndarray, colours: np.ndarray,
               semantic_logits: np.ndarray, cam: np.ndarray, width: int, height: int,
               settings: RasterSettings) -> _Plan:
    """Project, cull and bin into depth-sorted tile lists (the arguments of
    :func:`project_splats`)."""
    t0 = time.perf_counter()
    p = project_splats(means, log_radii, logits, colours, semantic_logits, cam, width, height,
                       settings)
    t0 = _lap("project", t0)
    tile_start, entry_splat, splat_start, slot_splat, entry_slot = bin_tiles(
        p.boxes, p.visible, p.depth_keys(), p.n_tiles_x, p.n_tiles_y, p.counts, p.chunk_entries)
    tile_order = interleaved_tiles(p.n_tiles_x * p.n_tiles_y, _threads())
    _lap("bin", t0)
    return _Plan(p.tab, p.probs, tile_start, entry_splat, splat_start, slot_splat, entry_slot,
                 tile_order, p.n_tiles_x, p.radii2d, p.opacities)


def _vector(t: Tensor, dtype: torch.dtype) -> np.ndarray:
    """[N] or [N, 1] as a contiguous [N] array."""
    return _numpy(t.reshape(t.shape[0]), dtype)


def rasterize_numba(
    means: Tensor,  # [N, 3]
    log_radii: Tensor,  # [N] or [N, 1]
    logit_opacities: Tensor,  # [N] or [N, 1]
    colours: Tensor,  # [N, 3]
    semantic_logits: Tensor | None,  # [N, C]
    camera: Camera,  # unbatched
    settings: RasterSettings,
) -> tuple[Tensor, Tensor, Tensor, Tensor, Tensor, Tensor, Tensor]:
    """Render one camera: (colour [H, W, 3], depth [H, W], silhouette [H, W], semantics
    [H, W, C], n_pixels [N] int32, weight_sum [N], radii2d [N] (0 where the splat drew nothing));
    the last three are detached statistics. The images are separate outputs of one autograd
    function (separate contiguous arrays), so that no slice or ``1 - T`` of theirs needs a
    backward of its own, and a loss reads them without strides."""
    if camera.intrinsics.requires_grad or camera.world_to_camera.requires_grad:
        raise ValueError("the numba backend does not differentiate the camera; "
                         "use backend='reference' for camera gradients")
    if means.dtype not in (torch.float32, torch.float64):
        raise TypeError(f"the numba backend renders float32 or float64, not {means.dtype}")
    if semantic_logits is None:
        semantic_logits = means.new_zeros(means.shape[0], 0)
    keep_freed_memory()
    return _NumbaRaster.apply(means, log_radii, logit_opacities, colours, semantic_logits,
                              camera_vector(camera, means.dtype), camera.width, camera.height,
                              settings)


def _grad_array(grad: Tensor | None, shape: tuple[int, ...], dtype: np.dtype) -> np.ndarray:
    """The incoming gradient of one image as a C-contiguous array (zeros when it is None)."""
    if grad is None:
        return np.zeros(shape, dtype)
    return np.ascontiguousarray(grad.detach().numpy(), dtype=dtype)


class _NumbaRaster(torch.autograd.Function):
    @staticmethod
    def forward(ctx, means, log_radii, logit_opacities, colours, semantic_logits, cam, width,
                height, settings):
        ctx.set_materialize_grads(False)  # unused outputs get no zero-filled gradients
        dtype = means.dtype
        n = means.shape[0]
        means_np = _numpy(means, dtype)
        plan = build_plan(means_np, _vector(log_radii, dtype), _vector(logit_opacities, dtype),
                          _numpy(colours, dtype), _numpy(semantic_logits, dtype), cam, width,
                          height, settings)
        np_dtype = plan.tab.dtype
        dt = np_dtype.type
        n_sem = plan.probs.shape[1]
        # Every pixel is written by its tile. Separate contiguous images: a loss reads them
        # without strides.
        out_colour = np.empty((height, width, 3), np_dtype)
        out_depth = np.empty((height, width), np_dtype)
        out_sem = np.empty((height, width, n_sem), np_dtype)
        out_trans = np.empty((height, width), np_dtype)
        out_last = np.empty((height, width), np.int32)
        n_entries = plan.entry_splat.shape[0]
        entry_hits = np.zeros(n_entries, np.int32)
        slot_stats = np.zeros((n_entries, 2), np_dtype)  # pixels reached, summed weight
        t0 = time.perf_counter()
        forward_tiles(plan.tab, plan.probs, plan.tile_start, plan.entry_splat, plan.entry_slot,
                      plan.tile_order, width, height, plan.n_tiles_x, dt(settings.alpha_max),
                      dt(settings.alpha_min), dt(settings.transmittance_min), out_colour,
                      out_depth, out_sem, out_trans, out_last, entry_hits, slot_stats)
        t0 = _lap("forward", t0)
        hits = np.empty(n, np.int32)
        wsum = np.empty(n, np_dtype)
        drawn_radii = np.empty(n, np_dtype)
        sum_stats(slot_stats, plan.slot_splat, plan.splat_start, plan.radii2d, hits, wsum,
                  drawn_radii)
        _lap("stats", t0)
        ctx.plan = plan
        ctx.means = means_np
        ctx.cam = cam
        ctx.entry_hits = entry_hits
        ctx.slot_stats = slot_stats
        ctx.out = (out_trans, out_last)
        ctx.settings = settings
        ctx.size = (width, height)
        ctx.shapes = (log_radii.shape, logit_opacities.shape)
        stats = (torch.from_numpy(hits), torch.from_numpy(wsum), torch.from_numpy(drawn_radii))
        ctx.mark_non_differentiable(*stats)
        silhouette = torch.from_numpy(np.subtract(dt(1.0), out_trans))
        return (torch.from_numpy(out_colour), torch.from_numpy(out_depth), silhouette,
                torch.from_numpy(out_sem), *stats)

    @staticmethod
    def backward(ctx, g_colour, g_depth, g_silhouette, g_semantics, _g_hits, _g_wsum,
                 _g_radii):
        plan: _Plan = ctx.plan
        settings: RasterSettings = ctx.settings
        width, height = ctx.size
        out_trans, out_last = ctx.out
        np_dtype = plan.tab.dtype
        dt = np_dtype.type
        n_sem = plan.probs.shape[1]
        gc = _grad_array(g_colour, (height, width, 3), np_dtype)
        gd = _grad_array(g_depth, (height, width), np_dtype)
        gs = _grad_array(g_silhouette, (height, width), np_dtype)  # dL/dT_final = -gs
        gsem = _grad_array(g_semantics, (height, width, n_sem), np_dtype)
        n_entries = plan.entry_splat.shape[0]
        # Only the slots of entries that reached a pixel are written (and summed).
        slot_grads = np.empty((n_entries, N_GEOM_GRADS + N_BASE + n_sem), np_dtype)
        t0 = time.perf_counter()
        backward_tiles(plan.tab, plan.probs, plan.tile_start, plan.entry_splat,
                       plan.entry_slot, plan.tile_order, width, height, plan.n_tiles_x,
                       dt(settings.alpha_max), dt(settings.alpha_min), out_trans, out_last,
                       ctx.entry_hits, gc, gd, gs, gsem, slot_grads)
        t0 = _lap("backward", t0)
        means, opacities, probs = ctx.means, plan.opacities, plan.probs
        g_means = np.empty_like(means)
        g_lr = np.empty_like(opacities)
        g_lo = np.empty_like(opacities)
        g_col = np.empty_like(means)
        g_sem = np.empty_like(probs)
        if means.shape[0] > 0:
            splat_gradients(slot_grads, ctx.slot_stats, plan.slot_splat, plan.splat_start,
                            means, plan.radii2d, opacities, probs, ctx.cam, dt(settings.near),
                            g_means, g_lr, g_lo, g_col, g_sem)
        _lap("gradients", t0)
        shape_lr, shape_lo = ctx.shapes
        return (torch.from_numpy(g_means), torch.from_numpy(g_lr).reshape(shape_lr),
                torch.from_numpy(g_lo).reshape(shape_lo), torch.from_numpy(g_col),
                torch.from_numpy(g_sem), None, None, None, None)
