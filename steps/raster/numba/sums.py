"""Per-splat sums of the per-entry outputs, in a fixed order (deterministic, independent of the
number of threads): the gradients of the raw parameters and the render statistics.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .common import _OPTS, _OPTS_IEEE, PROJECT_CHUNK, S_HITS, S_WSUM
from .projection import _project_backward_chunk

@njit(**_OPTS)
def _sum_chunk(slot_values, slot_stats, slot_splat, splat_start, i0, i1,
               out):  # pragma: no cover - compiled
    """out[i - i0] = the sum of splat i's slots (its entries, tile by tile, in that order) that
    reached a pixel (slot_stats[j, S_HITS] > 0; the others are never written and may hold
    anything), 0 for splats without any, for splats i0 .. i1 - 1. One flat pass over the
    chunk's slots (``slot_splat`` names each slot's splat), not a loop per splat, whose short,
    irregular trip counts would mispredict once or twice per splat."""
    n_col = slot_values.shape[1]
    zero = out.dtype.type(0.0)


    a = np.uint64(i0)
    for r in range(i1 - i0):
        for k in range(n_col):
            out[r, k] = 0.0
    for j in range(np.uint64(splat_start[i0]), np.uint64(splat_start[i1])):  # unsigned
        # indices: no wrap-around selects
        r = np.uint64(slot_splat[j]) - a
        hit = slot_stats[j, S_HITS] > 0.0
        for k in range(n_col):
            value = slot_values[j, k]  # loaded first, so that the select below vectorises
            out[r, k] += value if hit else zero  # a select, not a product: no NaN * 0


@njit(parallel=True, **_OPTS_IEEE)
def splat_gradients(slot_grads, slot_stats, slot_splat, splat_start, means, radii2d, opacities,
                    probs, cam, near, g_means, g_log_radii, g_logits, g_colours,
                    g_sem):  # pragma: no cover - compiled
    """Gradients of the raw parameters from the backward's per-entry gradients ``slot_grads``
    [E, 4 + F] (d/du, d/dv, d/dr2d, d/dopacity, d/dfeatures, splat-major slots), given the
    forward's projected radii, opacities and class probabilities. Per chunk of splats, one
    thread sums the chunk's slots (:func:`_sum_chunk`) into a small buffer that stays in cache
    and takes them through the projection's chain rule (:func:`_project_backward_chunk`): one
    parallel region, no [N, 4 + F] array of splat gradients written and read back. Splats that
    drew nothing get zero gradients throughout."""
    n = means.shape[0]
    n_col = slot_grads.shape[1]
    for c in prange((n + PROJECT_CHUNK - 1) // PROJECT_CHUNK):
        i0 = c * PROJECT_CHUNK
        i1 = min(n, (c + 1) * PROJECT_CHUNK)
        grads = np.empty((i1 - i0, n_col), slot_grads.dtype)
        _sum_chunk(slot_grads, slot_stats, slot_splat, splat_start, i0, i1, grads)
        _project_backward_chunk(i0, i1, means, radii2d, opacities, probs, cam, near, grads,
                                g_means, g_log_radii, g_logits, g_colours, g_sem)


@njit(parallel=True, **_OPTS)
def sum_stats(slot_stats, slot_splat, splat_start, radii2d, hits, wsum,
              drawn_radii):  # pragma: no cover - compiled
    """Per-splat pixel count and weight sum (tile by tile), and radii2d where the splat drew
    something (0 elsewhere); one flat pass per chunk of PROJECT_CHUNK splats, as in
    :func:`_sum_chunk`."""
    n = splat_start.shape[0] - 1
    for c in prange((n + PROJECT_CHUNK - 1) // PROJECT_CHUNK):
        i0 = c * PROJECT_CHUNK
        i1 = min(n, (c + 1) * PROJECT_CHUNK)
        for i in range(i0, i1):
            hits[i] = 0
            wsum[i] = 0.0
        for j in range(np.uint64(splat_start[i0]), np.uint64(splat_start[i1])):  # unsigned
            i = np.uint64(slot_splat[j])
            hits[i] += np.int32(slot_stats[j, S_HITS])
            wsum[i] += slot_stats[j, S_WSUM]
        for i in range(i0, i1):
            drawn_radii[i] = radii2d[i] if hits[i] > 0 else 0.0
