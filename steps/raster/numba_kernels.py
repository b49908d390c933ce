"""Numba CPU kernels: culling, depth sort, tile binning, forward and backward compositing.

Layout. The image is cut into TILE_W x TILE_H tiles; every (tile, splat) pair whose cutoff box
touches the tile is an *entry*; entries are grouped by tile and sorted inside a tile front to back
by (depth, index), which is the order of a global stable depth sort (there is none: sorting
inside tiles needs no gather of the splat table).
A tile is composited by one thread, splat after splat, over the tile rows the splat's box covers
(clipped to the range of rows that still have unfinished pixels, updated every LIVE_CHECK entries).
Per-pixel state lives in flat per-tile arrays indexed q = row * TILE_W + column, so that the rows of
one splat form one contiguous run of q. The splat loops step through a run with explicit vectors
(:mod:`steps.raster.simd`) of ROWS_PER_VECTOR tile rows: two rows (16 float32 lanes, one AVX-512
register) where the machine has AVX-512, one row (8 lanes) elsewhere. A run is widened to whole
vectors. The extra row changes nothing: it lies outside the splat's box (no pixel there passes
the cut-off and alpha tests), or it is a row that the clipping left out because all its pixels
were finished (forward) or finished in front of the splat (backward).

Gradients are written once per entry (no two threads ever write the same place) and summed per
splat afterwards in a fixed order: results are deterministic and do not depend on the number of
threads. Entries that reached no pixel leave their slot unwritten (the sums skip them), which
saves a random store per such entry. Memory is O(entries + pixels): nothing is ever allocated per
(splat, pixel) pair.

Backward, per tile, walks the entries back to front (3DGS style): the transmittance in front of a
splat is recovered as T_i = T_{i+1} / (1 - alpha_i) (alpha <= alpha_max keeps this exact enough).
The gradient needs the blend B_f of everything behind the splat only through
sum_f (f_i - B_f) g_f (g = dL/dout of the pixel), so one value per pixel, bg = sum_f B_f g_f, is
kept and updated as bg <- bg + alpha_i (sum_f f_i g_f - bg) (the running blend
B_f <- alpha_i f_i + (1 - alpha_i) B_f, weighted by g), instead of one blend per channel.
Entries that drew nothing in the forward pass are skipped.

Vectorisation notes (checked with ``inspect_asm``): the projection, the boxes and the softmax are
left to LLVM's vectoriser; every loop over the pixels of a run (colour, depth and semantic
channels, forward and backward) uses explicit vectors, and so does every sum over pixels: an
auto-vectorised float reduction (the reassociation flag) once summed in a different order in a
freshly compiled kernel and in the same kernel loaded from Numba's cache. The auto-vectorised
loops index arrays with unsigned integers (a signed index costs a wrap-around select that stops
the vectoriser; the other kernels index unsigned too, for the selects alone), loops that should
vectorise are sequential functions called per chunk from a prange loop (a prange loop itself was
not vectorised), ``error_model="numpy"`` removes the division-by-zero exit, and every float
scalar keeps the array dtype (an int - float32 expression is float64 in Numba and halves the
vector width).
pip's Numba has no vector ``exp``:
float32 kernels use a polynomial (on scalars and vectors alike), float64 kernels (for checking)
``math.exp``. The colour and depth channels are fused into the splat loops; semantic channels get
their own loops. The splat loops are inlined into the tile loops, and the table rows of entries a
few steps ahead are prefetched.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic, overload

from .numba_math import act_exp, log_sigmoid, sigmoid, softmax_rows
from .simd import (LANES, Vec, host_has_avx512, vcount, vfill, vfold, vget, vload, vload16,
                   vmin, vselect, vset, vstore, vstore16, vsum, vsum8)

TILE_W = LANES  # pixels: one tile row is one eight-lane vector
TILE_H = 32  # pixels
TILE_PIXELS = TILE_W * TILE_H
# Tile rows per vector in the splat loops: two (16 float32 lanes, one AVX-512 register) where the
# machine has AVX-512, else one. A splat's run of rows is padded to whole vectors; the padding
# rows change nothing (see the module docstring).
ROWS_PER_VECTOR = 2 if host_has_avx512() else 1
RUN_LANES = ROWS_PER_VECTOR * TILE_W
TILE_W_BITS = TILE_W.bit_length() - 1  # tile sizes are powers of two
TILE_H_BITS = TILE_H.bit_length() - 1
SLOT = TILE_PIXELS + 16  # stride of the per-pixel slots of a tile state: 1088 bytes, a multiple of
# 64 so that every vector of a 64-byte-aligned state is aligned too, and no multiple of 4 KiB (a
# guard against 4K aliasing between slots).
# The per-splat table, one 64-byte row per splat so that a tile reads one cache line per entry:
# centre u, v; s = 1 / (2 r^2); cut2 = (cutoff r)^2; opacity; r; colour and depth; box rows y0, y1.
T_U, T_V, T_S, T_CUT2, T_O, T_R, T_F0, T_Y0, T_Y1 = 0, 1, 2, 3, 4, 5, 6, 10, 11
N_TAB = 16
S_HITS, S_WSUM = 0, 1  # columns of the forward's per-slot statistics [E, 2] (render dtype):
# pixels reached (exact: at most TILE_PIXELS) and summed weight, in one row so that an entry
# writes one cache line
N_GEOM_GRADS = 4  # d/du, d/dv, d/dr2d, d/dopacity; feature gradients follow
N_BASE = 4  # feature channels fused into the splat loops (colour, depth); always present

_REASSOC = {"contract", "nsz", "reassoc"}
_OPTS = dict(cache=True, error_model="numpy", nogil=True)
_EXP_CENTRE = -2.25  # fexp is accurate around [-4.5, 0]: the falloff inside the 3-sigma cutoff
_EXP_SCALE = math.exp(_EXP_CENTRE)
_EXP_SHIFT = -_EXP_CENTRE / 8.0


@njit(inline="always", **_OPTS)
def _exp_poly(t):  # pragma: no cover - compiled
    """p(t)^8 (float32 scalar or vector), p the degree-6 Taylor polynomial of exp, evaluated in
    Estrin's scheme: four operations deep instead of Horner's six, for one operation more. The
    falloff heads the dependency chain of every splat step. The constant term is added last (to
    t + t^2 (...)): rounding 1 + t first and adding the rest to it cost 0.4e-6 of relative
    accuracy after the three squarings."""
    t2 = t * t
    b = t * np.float32(1.0 / 6.0) + np.float32(0.5)
    c = t * np.float32(1.0 / 120.0) + np.float32(1.0 / 24.0)
    p = np.float32(1.0) + (t + t2 * (b + t2 * (c + t2 * np.float32(1.0 / 720.0))))
    p = p * p
    p = p * p
    return p * p


@njit(**_OPTS)
def fexp(x):  # pragma: no cover - compiled
    """exp(x) for x <= 0 (float32 scalar or vector) as p(x / 8 + 9/32)^8 e^(-9/4), p the degree-6
    Taylor polynomial of exp: relative error < 1.1e-6 on [-4.5, 0] (the falloff inside the
    default 3-sigma cutoff), < 5e-6 down to -5.5 (where alpha = 1/255 for opaque splats); 12
    vector operations. Further below it stays positive and may overflow to inf, down to about
    -1e19, where t^2 overflows and the result becomes NaN: callers mask those lanes with
    selects, never by multiplying by 0. The kernels use the same polynomial through
    :func:`falloff`."""
    return _exp_poly(x * np.float32(0.125) + np.float32(_EXP_SHIFT)) * np.float32(_EXP_SCALE)


def falloff(t, dx2, dy2, s):  # pragma: no cover - replaced by the overload below
    """exp(-s (dx2 + dy2)) / falloff_scale: the Gaussian falloff of a splat (s = 1 / (2 r^2)) at
    squared offsets dx2, dy2 from its centre, without the constant factor that the callers fold
    into the opacity. float32 evaluates :func:`_exp_poly` at t = -(s / 8) (dx2 + dy2) + 9/32,
    which the splat loops compute from per-column and per-row parts; float64 (for checking)
    computes ``math.exp(-s * (dx2 + dy2))`` lane by lane and ignores t."""
    return math.exp(-s * (dx2 + dy2))


@overload(falloff)
def _falloff_impl(t, dx2, dy2, s):  # pragma: no cover - compiled
    dtype = t.dtype if isinstance(t, Vec) else t
    if dtype.bitwidth == 32:
        return lambda t, dx2, dy2, s: _exp_poly(t)
    if isinstance(t, Vec):
        lanes = t.lanes

        def exact(t, dx2, dy2, s):  # lane by lane
            d2 = dx2 + dy2
            out = d2
            for lane in range(lanes):
                out = vset(out, lane, math.exp(-s * vget(d2, lane)))
            return out
        return exact
    return lambda t, dx2, dy2, s: math.exp(-s * (dx2 + dy2))


def falloff_scale(x):  # pragma: no cover - replaced by the overload below
    """The factor from :func:`falloff` to the Gaussian, in the dtype of x: e^(-9/4) in float32,
    1 in float64."""
    return 1.0


@overload(falloff_scale)
def _falloff_scale_impl(x):  # pragma: no cover - compiled
    scale = np.float32(_EXP_SCALE) if x.bitwidth == 32 else 1.0
    return lambda x: scale


def _prefetch_codegen(write):
    def codegen(context, builder, signature, args):
        aryty, rowty = signature.args
        ary = context.make_array(aryty)(context, builder, args[0])
        inds = [context.cast(builder, args[1], rowty, types.intp)]
        inds += [context.get_constant(types.intp, 0)] * (aryty.ndim - 1)
        ptr = cgutils.get_item_pointer2(context, builder, data=ary.data,
                                        shape=cgutils.unpack_tuple(builder, ary.shape),
                                        strides=cgutils.unpack_tuple(builder, ary.strides),
                                        layout=aryty.layout, inds=inds, boundscheck=False)
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]), "llvm.prefetch.p0")
        # (address, read 0 / write 1, high temporal locality 3, data cache 1)
        builder.call(fn, [builder.bitcast(ptr, i8p), ir.Constant(i32, int(write)),
                          ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()
    return codegen


@intrinsic
def prefetch_row(typingctx, arr, row):  # pragma: no cover - compiled
    """Hint the CPU to fetch row ``row`` of an array into cache for reading (llvm.prefetch):
    tiles visit the splat table in depth order, which is random in memory."""
    if not isinstance(arr, types.Array) or not isinstance(row, types.Integer):
        return None
    return types.void(arr, row), _prefetch_codegen(False)


@intrinsic
def prefetch_row_write(typingctx, arr, row):  # pragma: no cover - compiled
    """:func:`prefetch_row` for a row about to be written."""
    if not isinstance(arr, types.Array) or not isinstance(row, types.Integer):
        return None
    return types.void(arr, row), _prefetch_codegen(True)


PREFETCH_AHEAD = 16  # entries


# ----------------------------------------------------------------------------------------------
# Culling, sorting, binning
# ----------------------------------------------------------------------------------------------


_OPTS_IEEE = dict(cache=True, error_model="numpy", nogil=True)  # no fastmath: IEEE rounding


_LOG_MARGIN = 1e-5  # added to 2 log(o / alpha_min): more than twice log_sigmoid's float32 error


@njit(inline="always", **_OPTS_IEEE)
def _box(u, v, r, o, log_o, z, width, height, near, cutoff, alpha_min, log_amin, o_faint,
         min_radius):  # pragma: no cover - compiled
    """(visible, x0, x1, y0, y1) of one splat: its pixel box [x0, x1] x [y0, y1] where it can
    reach alpha >= alpha_min inside the cutoff; (0, -1, 0, -1) for splats culled before the box
    (behind the near plane, too small or faint, non-finite). Branch-free, so that LLVM
    vectorises the loop around it: its inputs are replaced by 0 where they are culled (nothing
    non-finite reaches the conversions to integers), and the faint case is a select."""
    ok = (z > near) & (r >= min_radius) & (o >= alpha_min)
    ok = ok & (abs(u) < np.inf) & (abs(v) < np.inf) & (abs(r) < np.inf)
    uf = np.float64(u) if ok else 0.0
    vf = np.float64(v) if ok else 0.0
    rf = np.float64(r) if ok else 0.0
    # alpha >= alpha_min needs |d|^2 <= 2 r^2 log(o / alpha_min): a tighter box for faint
    # splats (o_faint = alpha_min exp(cutoff^2 / 2)); the per-pixel tests stay the exact
    # criterion, the box only has to contain them.
    k2_faint = 2.0 * ((np.float64(log_o) if ok else log_amin) - log_amin) + _LOG_MARGIN
    k2 = max(k2_faint if o < o_faint else np.float64(cutoff * cutoff), 0.0)
    reach = rf * math.sqrt(k2) * (1.0 + 1e-5) + 1e-5
    x0 = max(math.ceil(min(max(uf - reach - 0.5, -1.0), width + 1.0)), 0)
    x1 = min(math.floor(min(max(uf + reach - 0.5, -1.0), width + 1.0)), width - 1)
    y0 = max(math.ceil(min(max(vf - reach - 0.5, -1.0), height + 1.0)), 0)
    y1 = min(math.floor(min(max(vf + reach - 0.5, -1.0), height + 1.0)), height - 1)
    visible = ok & (x0 <= x1) & (y0 <= y1)
    return (visible, x0 if ok else 0, x1 if ok else -1, y0 if ok else 0,
            y1 if ok else -1)


@njit(inline="always", **_OPTS_IEEE)
def _table_row(i, u, v, r, o, f0, f1, f2, f3, visible, y0, y1, cutoff,
               tab):  # pragma: no cover - compiled
    """Splat i's table row (see T_*)."""
    cr = cutoff * r
    one = tab.dtype.type(1.0)
    tab[i, T_U] = u
    tab[i, T_V] = v
    tab[i, T_S] = one / (r * r + r * r) if visible else 0.0
    tab[i, T_CUT2] = cr * cr
    tab[i, T_O] = o
    tab[i, T_R] = r
    tab[i, T_F0] = f0
    tab[i, T_F0 + 1] = f1
    tab[i, T_F0 + 2] = f2
    tab[i, T_F0 + 3] = f3
    tab[i, T_Y0] = y0
    tab[i, T_Y1] = y1
    for c in range(T_Y1 + 1, N_TAB):
        tab[i, c] = 0.0


# ----------------------------------------------------------------------------------------------
# Projection (the operations and their order are those of steps.raster.projection)
# ----------------------------------------------------------------------------------------------

N_CAM = 17  # camera vector: K00, K01, K02, K11, K12, then the top 3 rows of world_to_camera


@njit(inline="always", **_OPTS_IEEE)
def _project_one(means, i, cam, near):  # pragma: no cover - compiled
    """Camera point (p0, p1, z), safe depth z_safe and normalised coordinates of Gaussian i."""
    x = means[i, 0]
    y = means[i, 1]
    zw = means[i, 2]
    p0 = cam[5] * x + cam[6] * y + cam[7] * zw + cam[8]
    p1 = cam[9] * x + cam[10] * y + cam[11] * zw + cam[12]
    z = cam[13] * x + cam[14] * y + cam[15] * zw + cam[16]
    zs = z if z > near else means.dtype.type(1.0)
    return p0, p1, z, zs, p0 / zs, p1 / zs


@njit(**_OPTS_IEEE)
def _project_chunk(i0, i1, means, log_radii, logits, colours, sem_logits, cam, width, height,
                   near, cutoff, alpha_min, min_radius, tab, boxes, visible, depths, radii2d,
                   opacities, probs, n_tiles_x, n_tiles_y, cells,
                   counts):  # pragma: no cover - compiled
    """:func:`project_and_cull` for splats i0 .. i1 - 1, in four loops: the activations (and
    the class softmax, :func:`steps.raster.numba_math.softmax_rows`), the
    projection and the boxes branch-free and vectorised by LLVM (the exponentials, divisions,
    roundings and square roots), then the table rows (scalar stores); then the chunk's entries
    are counted per tile into ``counts`` [T] (:func:`_count_chunk`, with the scratch grid
    ``cells``) while its boxes are in cache. Returns the chunk's number of entries. A function
    of its own, called per chunk from the parallel loop, with unsigned indices: written as
    prange loops, or with signed indices (wrap-around selects), the box loop is not vectorised
    and costs twice as much. The activations have a loop of their own: inside the projection
    loop they made the chunk 2-3x slower."""
    focal = means.dtype.type(0.5) * (cam[0] + cam[3])
    log_amin = math.log(alpha_min)
    o_faint = alpha_min * math.exp(0.5 * cutoff * cutoff)
    a = np.uint64(i0)
    b = np.uint64(i1)
    us = np.empty(i1 - i0, means.dtype)  # by position in the chunk
    vs = np.empty(i1 - i0, means.dtype)
    log_os = np.empty(i1 - i0, means.dtype)
    flat_boxes = boxes.reshape(-1)
    for i in range(a, b):
        radii2d[i] = act_exp(log_radii[i])  # the radius, until the next loop divides it by z
        opacities[i] = sigmoid(logits[i])
        log_os[i - a] = log_sigmoid(logits[i])
    if sem_logits.shape[1] > 0:  # a guard in the callee made its loops 15% slower
        softmax_rows(sem_logits, i0, i1, probs)
    for i in range(a, b):
        p0, p1, z, zs, xn, yn = _project_one(means, i, cam, near)
        us[i - a] = cam[0] * xn + cam[1] * yn + cam[2]
        vs[i - a] = cam[3] * yn + cam[4]
        radii2d[i] = focal * radii2d[i] / zs
        depths[i] = z
    for i in range(a, b):
        vis, x0, x1, y0, y1 = _box(us[i - a], vs[i - a], radii2d[i], opacities[i],
                                   log_os[i - a], depths[i], width, height, near, cutoff,
                                   alpha_min, log_amin, o_faint, min_radius)
        visible[i] = vis
        q = np.uint64(4) * i
        flat_boxes[q] = x0
        flat_boxes[q + np.uint64(1)] = x1
        flat_boxes[q + np.uint64(2)] = y0
        flat_boxes[q + np.uint64(3)] = y1
    for i in range(a, b):
        _table_row(i, us[i - a], vs[i - a], radii2d[i], opacities[i], colours[i, 0],
                   colours[i, 1], colours[i, 2], depths[i], visible[i], boxes[i, 2], boxes[i, 3],
                   cutoff, tab)
    return _count_chunk(boxes, visible, i0, i1, n_tiles_x, n_tiles_y, cells, counts)


PROJECT_CHUNK = 4096  # splats per chunk of project_and_cull: its temporaries stay in cache


def n_project_chunks(n):
    """The number of splat chunks of project_and_cull (and of the binning's counts)."""
    return (n + PROJECT_CHUNK - 1) // PROJECT_CHUNK


@njit(parallel=True, **_OPTS_IEEE)
def project_and_cull(means, log_radii, logits, colours, sem_logits, cam, width, height, near,
                     cutoff, alpha_min, min_radius, tab, boxes, visible, depths, radii2d,
                     opacities, probs, n_tiles_x, n_tiles_y, counts,
                     chunk_entries):  # pragma: no cover - compiled
    """Project Gaussians (r = exp(log r), o = sigmoid(logit), mu2d = K E mu / z, r2d = f r / z,
    class probabilities softmax(semantic logits) [N, C], C >= 0) and fill the table, boxes,
    visibility, depths, radii2d, opacities and probs; count each chunk's
    (tile, splat) entries for :func:`bin_tiles`: counts [n_project_chunks(N), T] per chunk and
    tile, chunk_entries [n_project_chunks(N) + 1] the chunk totals from index 1 on. The
    activations are :mod:`steps.raster.numba_math`'s vectorisable ones (in float32 within 2 ulp
    of PyTorch's; the faint-splat boxes take log(o) from the logit directly)."""
    n = means.shape[0]
    for c in prange((n + PROJECT_CHUNK - 1) // PROJECT_CHUNK):
        cells = np.empty((n_tiles_y + 1) * (n_tiles_x + 1), np.int64)
        chunk_entries[c + 1] = _project_chunk(
            c * PROJECT_CHUNK, min(n, (c + 1) * PROJECT_CHUNK), means, log_radii, logits,
            colours, sem_logits, cam, width, height, near, cutoff, alpha_min, min_radius, tab,
            boxes, visible, depths, radii2d, opacities, probs, n_tiles_x, n_tiles_y, cells,
            counts[c])


@njit(**_OPTS_IEEE)
def _project_backward_chunk(i0, i1, means, radii2d, opacities, probs, cam, near, grads, g_means,
                            g_log_radii, g_logits, g_colours,
                            g_sem):  # pragma: no cover - compiled
    """The projection's chain rule for splats i0 .. i1 - 1, whose splat gradients are the rows
    of ``grads`` [i1 - i0, 4 + F] (by position in the chunk): one branch-free loop with
    unsigned indices (0.86-0.91 of the time of the prange loop over splats it replaced; LLVM
    vectorises it only with flat output arrays, which gained nothing more: the loop is bound by
    memory, not arithmetic), then the softmax backward of the class probabilities."""
    one = means.dtype.type(1.0)
    zero = means.dtype.type(0.0)
    a = np.uint64(i0)
    b = np.uint64(i1)
    for i in range(a, b):
        gu = grads[i - a, 0]
        gv = grads[i - a, 1]
        gr = grads[i - a, 2]
        go = grads[i - a, 3]
        p0, p1, z, zs, xn, yn = _project_one(means, i, cam, near)
        r2d = radii2d[i]
        g_xn = gu * cam[0]
        g_yn = gu * cam[1] + gv * cam[3]
        g_zs = -(g_xn * xn + g_yn * yn + gr * r2d) / zs  # xn = p0 / zs, yn, r2d = f r / zs
        g_p0 = g_xn / zs
        g_p1 = g_yn / zs
        g_z = grads[i - a, 4 + 3] + (g_zs if z > near else zero)  # the depth feature, and zs
        for c in range(3):  # p = E[:3, :3] mu + t
            g_means[i, c] = cam[5 + c] * g_p0 + cam[9 + c] * g_p1 + cam[13 + c] * g_z
        g_log_radii[i] = gr * r2d
        o = opacities[i]
        g_logits[i] = go * o * (one - o)
        for c in range(3):
            g_colours[i, c] = grads[i - a, 4 + c]
    n_c = probs.shape[1]
    if n_c > 0:
        for i in range(a, b):  # softmax backward: p (g - p . g)
            dot = zero
            for c in range(n_c):
                dot += probs[i, c] * grads[i - a, 8 + c]
            for c in range(n_c):
                g_sem[i, c] = probs[i, c] * (grads[i - a, 8 + c] - dot)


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


@njit(**_OPTS)
def _radix_sort_by_key(keys, vals, vals2, n_bytes):  # pragma: no cover - compiled
    """Stable in-place sort of (keys, vals, vals2) by unsigned keys of ``n_bytes`` bytes: LSD
    radix, 8-bit digits, passes whose digit is the same for every key skipped."""
    n = keys.shape[0]
    if n < 2:
        return
    count = np.empty(257, np.int64)
    src_k, src_v, src_w = keys, vals, vals2
    dst_k = np.empty_like(keys)
    dst_v = np.empty_like(vals)
    dst_w = np.empty_like(vals2)
    for byte in range(n_bytes):
        shift = 8 * byte
        count[:] = 0
        for j in range(n):
            count[((src_k[j] >> shift) & 255) + 1] += 1
        if count[((src_k[0] >> shift) & 255) + 1] == n:
            continue  # one digit value for all keys: this pass would not move anything
        for d in range(256):
            count[d + 1] += count[d]
        for j in range(n):
            d = (src_k[j] >> shift) & 255
            pos = count[d]
            count[d] = pos + 1
            dst_k[pos] = src_k[j]
            dst_v[pos] = src_v[j]
            dst_w[pos] = src_w[j]
        src_k, src_v, src_w, dst_k, dst_v, dst_w = dst_k, dst_v, dst_w, src_k, src_v, src_w
    if src_k is not keys:
        keys[:] = src_k
        vals[:] = src_v
        vals2[:] = src_w


@njit(**_OPTS)
def _radix_sort_packed(packed, tmp):  # pragma: no cover - compiled
    """Stable LSD radix sort of uint64 words by their upper 32 bits (8-bit digits; the four
    histograms in one pass; passes whose digit is the same for every word skipped). Returns the
    array (``packed`` or ``tmp``) that holds the result. One word per element moves half the
    bytes of a (key, value, value) triple and issues one store instead of three."""
    n = packed.shape[0]
    count = np.zeros((4, 256), np.int32)
    for j in range(np.uint64(n)):  # unsigned indices: no wrap-around selects
        x = np.uint32(packed[j] >> np.uint64(32))
        count[0, x & np.uint32(255)] += 1
        count[1, (x >> np.uint32(8)) & np.uint32(255)] += 1
        count[2, (x >> np.uint32(16)) & np.uint32(255)] += 1
        count[3, x >> np.uint32(24)] += 1
    src = packed
    dst = tmp
    for b in range(4):
        shift = np.uint64(32 + 8 * b)
        if n == 0 or count[b, np.uint32(src[0] >> shift) & np.uint32(255)] == n:
            continue  # one digit value for all keys: this pass would not move anything
        total = np.int32(0)
        for d in range(256):
            c = count[b, d]
            count[b, d] = total
            total += c
        for j in range(np.uint64(n)):
            x = src[j]
            d = np.uint32(x >> shift) & np.uint32(255)
            pos = count[b, d]
            count[b, d] = pos + np.int32(1)
            dst[np.uint32(pos)] = x
        src, dst = dst, src
    return src


@njit(inline="always", **_OPTS)
def _sort_tile(depth_keys, raw_splat, raw_slot, slot_splat, e0, e1, packed, tmp, entry_key,
               entry_splat, entry_slot):  # pragma: no cover - compiled
    """Entries e0 .. e1 - 1 of one tile (in index order) into entry_splat / entry_slot, stably
    sorted by depth key. 32-bit keys: the placing pass wrote each entry as one uint64 word,
    depth bits << 32 | slot, into ``packed``; they are sorted by their upper half and the splat
    is read back through slot_splat. 64-bit keys (float64 depths): the (splat, slot) pairs in
    raw_splat / raw_slot, by the three-array sort."""
    n = e1 - e0
    if depth_keys.itemsize == 4:
        b = np.uint64(e0)
        res = _radix_sort_packed(packed[e0:e1], tmp[e0:e1])
        for j in range(np.uint64(n)):  # unsigned indices: no wrap-around selects
            slot = res[j] & np.uint64(0xFFFFFFFF)
            entry_slot[b + j] = slot
            entry_splat[b + j] = slot_splat[slot]
    else:
        for j in range(e0, e1):
            entry_splat[j] = raw_splat[j]
            entry_slot[j] = raw_slot[j]
            entry_key[j] = depth_keys[raw_splat[j]]
        _radix_sort_by_key(entry_key[e0:e1], entry_splat[e0:e1], entry_slot[e0:e1],
                           depth_keys.itemsize)


@njit(inline="always", **_OPTS)
def _tile_span(boxes, visible, i):  # pragma: no cover - compiled
    """(tx0, tx1, ty0, ty1, v): the tiles splat i's box touches and v = 1 if it is visible;
    (0, 0, 0, 0, 0) if it is not, so that callers can use the span without a branch (boxes of
    visible splats are non-negative: shifts, not floor division)."""
    v = visible[i]
    return ((boxes[i, 0] >> TILE_W_BITS) if v else 0, (boxes[i, 1] >> TILE_W_BITS) if v else 0,
            (boxes[i, 2] >> TILE_H_BITS) if v else 0, (boxes[i, 3] >> TILE_H_BITS) if v else 0,
            np.int64(v))


@njit(**_OPTS)
def _count_chunk(boxes, visible, i0, i1, n_tiles_x, n_tiles_y, cells,
                 counts):  # pragma: no cover - compiled
    """counts[t] = entries of splats i0 .. i1 - 1 in tile t; returns their total. Each splat adds
    +-1 at the four corners of its tile rectangle in a (n_tiles_y + 1) x (n_tiles_x + 1)
    difference grid ``cells`` (four increments, no loop over its tiles: no mispredicted trip
    counts), and a 2-D prefix sum turns the grid into counts."""
    grid_w = np.uint64(n_tiles_x + 1)
    cells[:] = 0
    run = 0
    one = np.uint64(1)
    for i in range(np.uint64(i0), np.uint64(i1)):  # unsigned indices: no wrap-around selects
        tx0, tx1, ty0, ty1, v = _tile_span(boxes, visible, i)
        top = np.uint64(ty0) * grid_w
        bottom = np.uint64(ty1 + 1) * grid_w
        cells[top + np.uint64(tx0)] += v
        cells[top + np.uint64(tx1) + one] -= v
        cells[bottom + np.uint64(tx0)] -= v
        cells[bottom + np.uint64(tx1) + one] += v
        run += v * (tx1 - tx0 + 1) * (ty1 - ty0 + 1)
    for ty in range(n_tiles_y):
        acc = 0
        for tx in range(n_tiles_x):
            acc += cells[ty * (n_tiles_x + 1) + tx]
            above = counts[(ty - 1) * n_tiles_x + tx] if ty > 0 else 0
            counts[ty * n_tiles_x + tx] = acc + above
    return run


@njit(**_OPTS)
def _place_chunk(boxes, visible, depth_keys, i0, i1, n_tiles_x, slot0, offsets, packed,
                 raw_splat, raw_slot, slot_splat, splat_start):  # pragma: no cover - compiled
    """Writes the entries of splats i0 .. i1 - 1 (tile by tile, row-major) at offsets[t] of
    their tiles (advancing them), and their slots from slot0 on: for 32-bit depth keys one word
    per entry, depth bits << 32 | slot, into ``packed`` (one scattered store per entry; the
    (splat, slot) pairs of two arrays were two, to two cache lines), for 64-bit keys the pair
    into raw_splat / raw_slot. (A fixed, branch-free loop of four steps for the 98% of splats
    touching at most four tiles measured 1.3x slower on one thread, a single loop over the
    splat's tiles the same: this pass is not bound by its mispredicted trip counts.)"""
    narrow = depth_keys.itemsize == 4
    slot = np.uint64(slot0)
    one = np.uint64(1)
    for i in range(np.uint64(i0), np.uint64(i1)):  # unsigned indices: no wrap-around selects
        splat_start[i] = slot
        tx0, tx1, ty0, ty1, v = _tile_span(boxes, visible, i)
        if not v:
            continue
        key = np.uint64(depth_keys[i]) << np.uint64(32)  # used for 32-bit keys only
        for ty in range(ty0, ty1 + 1):
            for tx in range(tx0, tx1 + 1):
                t = np.uint64(ty * n_tiles_x + tx)
                e = np.uint64(offsets[t])
                offsets[t] = e + one
                if narrow:
                    packed[e] = key | slot
                else:
                    raw_splat[e] = i
                    raw_slot[e] = slot
                slot_splat[slot] = i
                slot += one


@njit(parallel=True, **_OPTS)
def bin_tiles(boxes, visible, depth_keys, n_tiles_x, n_tiles_y, counts,
              chunk_entries):  # pragma: no cover - compiled
    """Entries grouped by tile and sorted front to back inside a tile by (depth, index).

    ``depth_keys`` are unsigned keys that order like the depths (the bit patterns of positive
    float depths); counts [C, T] and chunk_entries [C + 1] are :func:`project_and_cull`'s
    per-chunk entry counts (C chunks of PROJECT_CHUNK splats). Returns tile_start [T + 1],
    entry_splat [E] (input index of each entry's splat), splat_start [N + 1], slot_splat [E]
    (the splat of each slot) and entry_slot [E]: where each entry's per-entry outputs go in
    splat-major order (splat i owns slots splat_start[i] .. splat_start[i + 1] - 1, tile by
    tile), so that the per-splat sums read contiguous memory. The chunks are placed
    (:func:`_place_chunk`) in parallel, then each tile is sorted. splat_start is written by the
    placing pass from each chunk's entry count, not by a serial prefix sum over the splats."""
    n = boxes.shape[0]
    n_tiles = n_tiles_x * n_tiles_y
    n_chunks = counts.shape[0]
    chunk = PROJECT_CHUNK
    chunk_entries[0] = 0
    tile_start = np.zeros(n_tiles + 1, np.int64)
    offsets = np.empty((n_chunks, n_tiles), np.int64)  # where chunk c starts writing in tile t
    total = 0
    for t in range(n_tiles):
        tile_start[t] = total
        for c in range(n_chunks):
            offsets[c, t] = total
            total += counts[c, t]
    tile_start[n_tiles] = total
    for c in range(n_chunks):  # where each chunk's slots start (splat-major order)
        chunk_entries[c + 1] += chunk_entries[c]
    splat_start = np.empty(n + 1, np.int64)  # filled by the placing pass: no serial prefix sum
    splat_start[n] = total
    narrow = depth_keys.itemsize == 4
    # Entries in index order inside each tile: packed words (32-bit keys) or pairs (64-bit)
    packed = np.empty(total if narrow else 0, np.uint64)
    raw_splat = np.empty(0 if narrow else total, np.int32)
    raw_slot = np.empty(0 if narrow else total, np.int32)
    slot_splat = np.empty(total, np.int32)
    for c in prange(n_chunks):
        _place_chunk(boxes, visible, depth_keys, min(n, c * chunk), min(n, (c + 1) * chunk),
                     n_tiles_x, chunk_entries[c], offsets[c], packed, raw_splat, raw_slot,
                     slot_splat, splat_start)
    tmp = np.empty(total if narrow else 0, np.uint64)
    entry_key = np.empty(0 if narrow else total, depth_keys.dtype)
    entry_splat = np.empty(total, np.int32)
    entry_slot = np.empty(total, np.int32)
    for t in prange(n_tiles):  # stable sort by depth: ties keep the index order
        _sort_tile(depth_keys, raw_splat, raw_slot, slot_splat, tile_start[t], tile_start[t + 1],
                   packed, tmp, entry_key, entry_splat, entry_slot)
    return tile_start, entry_splat, splat_start, slot_splat, entry_slot


@njit(**_OPTS)
def interleaved_tiles(n_tiles, n_threads):  # pragma: no cover - compiled
    """A tile order whose equal contiguous chunks (Numba's static schedule) hand each thread
    every n_threads-th tile, which balances busy and empty image regions."""
    order = np.empty(n_tiles, np.int64)
    j = 0
    for k in range(n_threads):
        for t in range(k, n_tiles, n_threads):
            order[j] = t
            j += 1
    return order


# ----------------------------------------------------------------------------------------------
# Per-splat loops over one contiguous run of tile pixels [q0, q0 + nq)
#
# A tile's per-pixel state is one flat array of slots of SLOT >= TILE_PIXELS values each (the slot
# numbers below), so that every access is st[slot * SLOT + q]: LLVM then proves the accesses of one
# loop independent (constant distances of at least a vector) and needs no runtime alias checks.
# ----------------------------------------------------------------------------------------------

S_TRANS, S_LAST, S_XQ, S_YQ, S_WEIGHT = 0, 1, 2, 3, 4  # forward and backward
S_ACC = 5  # forward, 4 slots: blended colour and depth in front of the splat
N_FWD_SLOTS = S_ACC + N_BASE
S_BG = S_ACC  # backward: sum_f B_f g_f, the blend B behind the splat weighted by the pixel's dL/df
S_GRAD_TT = S_ACC + N_BASE  # backward: dL/dT_final * T_final
S_GRAD = S_GRAD_TT + 1  # 4 slots: dL/d(colour, depth) of the pixel
S_A, S_T, S_INV, S_G, S_D = range(S_GRAD + N_BASE, S_GRAD + N_BASE + 5)  # semantic case buffers
N_BWD_SLOTS = S_D + 1


_vload_run = vload16 if ROWS_PER_VECTOR == 2 else vload  # RUN_LANES consecutive values
_vstore_run = vstore16 if ROWS_PER_VECTOR == 2 else vstore


@njit(inline="always", **_OPTS)
def _splat_setup(st, q0, u, v, s, cut2, o):  # pragma: no cover - compiled
    """What a splat's run needs before its first step, for forward and backward: its per-lane
    constants over a run vector (lane = tile column, the same in every step: dx, dx^2,
    cut2 - dx^2, the column part of the falloff argument), the row offsets dy of the first step
    (carried from step to step with one addition) and the opacity times falloff_scale."""
    dx = _vload_run(st, S_XQ * SLOT) - u
    dx2 = dx * dx
    dy = _vload_run(st, S_YQ * SLOT + q0) - v
    return (dx, dx2, cut2 - dx2, dx2 * (s * -0.125) + _EXP_SHIFT, dy,
            o * falloff_scale(o))


@njit(inline="always", **_OPTS)
def _alpha(dy, dx2, rem, tc, s, o_scaled, alpha_max):  # pragma: no cover - compiled
    """(dy^2, G / falloff_scale, o G, alpha, inside the cut-off) over the RUN_LANES pixels of a
    step whose row offsets are dy (``_splat_setup`` gives dx2, rem, tc and o_scaled): the one
    alpha computation of forward and backward."""
    dy2 = dy * dy
    g = falloff(dy2 * (s * -0.125) + tc, dx2, dy2, s)
    a_raw = g * o_scaled
    return dy2, g, a_raw, vmin(a_raw, vfill(dy, alpha_max)), dy2 <= rem


@njit(inline="always", **_OPTS)
def _add_into(st, slot, q, value):  # pragma: no cover - compiled
    _vstore_run(st, slot * SLOT + q, _vload_run(st, slot * SLOT + q) + value)


@njit(inline="always", **_OPTS)
def _forward_splat(st, q0, nq, u, v, s, cut2, o, alpha_max, alpha_min, t_min, k, f0, f1, f2,
                   f3, keep_weight):  # pragma: no cover - compiled
    """Blend one splat into the tile state (colour and depth included), RUN_LANES pixels per
    step; returns (pixels it reached, its summed weight) and, with ``keep_weight`` (semantic
    channels follow), leaves its weights in the S_WEIGHT slot.

    S_TRANS holds T of live pixels and -T of finished ones (the sign is the stop flag), S_LAST
    the index of the last splat drawn (as a float)."""
    n_hit = 0
    w_sum = vfill(_vload_run(st, S_XQ * SLOT), 0.0)
    _, dx2, rem, tc, dy, o_scaled = _splat_setup(st, q0, u, v, s, cut2, o)
    for j in range(0, nq, RUN_LANES):
        q = q0 + j
        _, _, _, a, inside = _alpha(dy, dx2, rem, tc, s, o_scaled, alpha_max)
        dy = dy + ROWS_PER_VECTOR
        zero = vfill(dy, 0.0)
        t = _vload_run(st, S_TRANS * SLOT + q)
        ok = inside & (a >= alpha_min) & (t > zero)
        w_raw = a * t
        t_next = t - w_raw  # T (1 - alpha) in one operation less
        goes_on = t_next >= t_min
        inc = ok & goes_on
        stop = ok & ~goes_on
        w = vselect(inc, w_raw, zero)
        if keep_weight:  # a constant in each inlined copy (see forward_tiles)
            _vstore_run(st, S_WEIGHT * SLOT + q, w)
        _vstore_run(st, S_TRANS * SLOT + q, vselect(inc, t_next, vselect(stop, -t, t)))
        _vstore_run(st, S_LAST * SLOT + q,
                    vselect(inc, vfill(dy, k), _vload_run(st, S_LAST * SLOT + q)))
        _add_into(st, S_ACC, q, w * f0)
        _add_into(st, S_ACC + 1, q, w * f1)
        _add_into(st, S_ACC + 2, q, w * f2)
        _add_into(st, S_ACC + 3, q, w * f3)
        n_hit += vcount(inc)
        w_sum = w_sum + w
    return n_hit, vsum(w_sum)


@njit(inline="always", **_OPTS)
def _sem_slots(n_sem):  # pragma: no cover - compiled
    """Slots of a tile's semantic buffers: the channels rounded up to whole groups of four (the
    padded channels hold zeros throughout)."""
    return max((n_sem + 3) // 4 * 4, 1)


@njit(inline="always", **_OPTS)
def _four_probs(probs, i, f):  # pragma: no cover - compiled
    """probs[i, f .. f + 3], with 0 for channels past the last (a padded group)."""
    n = probs.shape[1]
    zero = probs.dtype.type(0.0)
    return (probs[i, f], probs[i, f + 1] if f + 1 < n else zero,
            probs[i, f + 2] if f + 2 < n else zero, probs[i, f + 3] if f + 3 < n else zero)


@njit(inline="always", **_OPTS)
def _accumulate(sem, st, q0, nq, probs, i):  # pragma: no cover - compiled
    """sem[f] += weight * probs[i, f] over the run, for the semantic channels, four channels per
    pass with explicit run vectors, the last group padded with zero channels (``sem`` has
    :func:`_sem_slots` slots; with 7 classes two passes of 4 + 4 channels instead of four of
    4 + 1 + 1 + 1 took 0.986-0.991 of the step)."""
    for f in range(0, probs.shape[1], 4):
        v0, v1, v2, v3 = _four_probs(probs, i, f)
        base = f * SLOT + q0
        for j in range(0, nq, RUN_LANES):
            w = _vload_run(st, S_WEIGHT * SLOT + q0 + j)
            p = base + j
            _vstore_run(sem, p, _vload_run(sem, p) + w * v0)
            _vstore_run(sem, p + SLOT, _vload_run(sem, p + SLOT) + w * v1)
            _vstore_run(sem, p + 2 * SLOT, _vload_run(sem, p + 2 * SLOT) + w * v2)
            _vstore_run(sem, p + 3 * SLOT, _vload_run(sem, p + 3 * SLOT) + w * v3)


@njit(inline="always", **_OPTS)
def _backward_step(st, q, dy, dx2, rem, tc, s, o_scaled, alpha_max, alpha_min, k, f0, f1, f2,
                   f3):  # pragma: no cover - compiled
    """One splat undone over the RUN_LANES pixels at q, whose row offsets are dy (T and bg
    updated in the state): (dy^2, alpha, T in front of the splat, 1 / (1 - alpha),
    G / falloff_scale where alpha is not clamped (0 where it is), sum_f (f_i - B_f) g_f, the
    weight alpha T); alpha = 0 where the splat did not count in the forward (outside the cut-off,
    below alpha_min, or behind the pixel's last contributor)."""
    dy2, g, a_raw, a, inside = _alpha(dy, dx2, rem, tc, s, o_scaled, alpha_max)
    zero = vfill(dy, 0.0)
    ok = inside & (a >= alpha_min) & (_vload_run(st, S_LAST * SLOT + q) >= k)
    a = vselect(ok, a, zero)
    inv = 1.0 / (1.0 - a)
    t = _vload_run(st, S_TRANS * SLOT + q) * inv
    _vstore_run(st, S_TRANS * SLOT + q, t)
    bg = _vload_run(st, S_BG * SLOT + q)
    d = (_vload_run(st, S_GRAD * SLOT + q) * f0 + _vload_run(st, (S_GRAD + 1) * SLOT + q) * f1
         + _vload_run(st, (S_GRAD + 2) * SLOT + q) * f2
         + _vload_run(st, (S_GRAD + 3) * SLOT + q) * f3 - bg)  # sum_f (f_i - B_f) g_f
    _vstore_run(st, S_BG * SLOT + q, bg + a * d)
    gm = vselect(ok & (a_raw <= alpha_max), g, zero)  # 0 where alpha is clamped
    return dy2, a, t, inv, gm, d, a * t


@njit(inline="always", **_OPTS)
def _to8(x):  # pragma: no cover - compiled
    """A run vector summed down to eight lanes (for :func:`vsum8`)."""
    if ROWS_PER_VECTOR == 2:
        return vfold(x)
    return x


@njit(inline="always", **_OPTS)
def _backward_splat(st, q0, nq, u, v, s, cut2, o, alpha_max, alpha_min, k, f0, f1, f2, f3,
                    keep):  # pragma: no cover - compiled
    """Undo one splat, back to front, over the run and return its gradient sums
    (sum c dx, sum c dy, sum c d2, sum c, dL/df0..3, as eight-lane partial sums for one
    :func:`vsum8`) with c = dL/dalpha G / falloff_scale: the
    geometry gradients are these times o falloff_scale (for u, v, r) and falloff_scale (for o);
    see :func:`_geometry_grads`.

    The per-lane column offset dx is the same in every step, so sum c dx is taken as
    sum_lanes dx sum_steps c at the end, and sum c d2 as sum c dy^2 + sum_lanes dx^2 sum_steps c.
    With ``keep`` (semantic channels follow) the geometry sums are left to
    :func:`_backward_geometry` and alpha, T, 1 / (1 - alpha), G / falloff_scale and the partial
    dL/dalpha go to the buffer slots."""
    dx, dx2, rem, tc, dy, o_scaled = _splat_setup(st, q0, u, v, s, cut2, o)
    zero = vfill(dx, 0.0)
    sy, sd, so = zero, zero, zero
    s0, s1, s2, s3 = zero, zero, zero, zero
    for j in range(0, nq, RUN_LANES):
        q = q0 + j
        dy2, a, t, inv, gm, d, w = _backward_step(st, q, dy, dx2, rem, tc, s, o_scaled,
                                                  alpha_max, alpha_min, k, f0, f1, f2, f3)
        s0 += w * _vload_run(st, S_GRAD * SLOT + q)
        s1 += w * _vload_run(st, (S_GRAD + 1) * SLOT + q)
        s2 += w * _vload_run(st, (S_GRAD + 2) * SLOT + q)
        s3 += w * _vload_run(st, (S_GRAD + 3) * SLOT + q)
        if keep:  # the same for every step: a predicted branch
            _vstore_run(st, S_A * SLOT + q, a)
            _vstore_run(st, S_T * SLOT + q, t)
            _vstore_run(st, S_INV * SLOT + q, inv)
            _vstore_run(st, S_G * SLOT + q, gm)
            _vstore_run(st, S_D * SLOT + q, d)
        else:
            c = (d * t - _vload_run(st, S_GRAD_TT * SLOT + q) * inv) * gm
            sy += c * dy
            sd += c * dy2
            so += c
        dy = dy + ROWS_PER_VECTOR
    sx = so * dx
    sd = sd + so * dx2
    return (_to8(sx), _to8(sy), _to8(sd), _to8(so), _to8(s0), _to8(s1), _to8(s2), _to8(s3))


@njit(inline="always", **_OPTS)
def _backward_features(sem, sem_grad, st, q0, nq, probs, i, out, e):  # pragma: no cover
    """Semantic channels: dL/df_i into out[e, N_GEOM_GRADS + N_BASE + f], their dL/dalpha share
    into S_D, and the blends behind the splat (``sem``) updated; four channels per pass over the
    run, the last group padded as in :func:`_accumulate` (zero probabilities and gradients: they
    add nothing and are not written out). Explicit run vectors, like the colour channels', and
    one transposing reduction per group: the sums do not depend on how LLVM vectorises (its
    auto-vectorised version of these loops, beside the explicit vectors of the geometry sums,
    was left scalar)."""
    n_sem = probs.shape[1]
    col = N_GEOM_GRADS + N_BASE
    zero = vfill(_vload_run(st, S_A * SLOT + q0), 0.0)
    z8 = _to8(zero)
    for f in range(0, n_sem, 4):
        v0, v1, v2, v3 = _four_probs(probs, i, f)
        base = f * SLOT + q0
        s0, s1, s2, s3 = zero, zero, zero, zero
        for j in range(0, nq, RUN_LANES):
            q = q0 + j
            p = base + j
            a = _vload_run(st, S_A * SLOT + q)
            at = a * _vload_run(st, S_T * SLOT + q)
            g0 = _vload_run(sem_grad, p)
            g1 = _vload_run(sem_grad, p + SLOT)
            g2 = _vload_run(sem_grad, p + 2 * SLOT)
            g3 = _vload_run(sem_grad, p + 3 * SLOT)
            h0 = _vload_run(sem, p)  # B_f, the blend behind the splat
            h1 = _vload_run(sem, p + SLOT)
            h2 = _vload_run(sem, p + 2 * SLOT)
            h3 = _vload_run(sem, p + 3 * SLOT)
            d0 = v0 - h0
            d1 = v1 - h1
            d2 = v2 - h2
            d3 = v3 - h3
            _add_into(st, S_D, q, d0 * g0 + d1 * g1 + d2 * g2 + d3 * g3)
            s0 += at * g0
            s1 += at * g1
            s2 += at * g2
            s3 += at * g3
            _vstore_run(sem, p, h0 + a * d0)
            _vstore_run(sem, p + SLOT, h1 + a * d1)
            _vstore_run(sem, p + 2 * SLOT, h2 + a * d2)
            _vstore_run(sem, p + 3 * SLOT, h3 + a * d3)
        r = vsum8(_to8(s0), _to8(s1), _to8(s2), _to8(s3), z8, z8, z8, z8)
        out[e, col + f] = vget(r, 0)
        if f + 1 < n_sem:
            out[e, col + f + 1] = vget(r, 1)
        if f + 2 < n_sem:
            out[e, col + f + 2] = vget(r, 2)
        if f + 3 < n_sem:
            out[e, col + f + 3] = vget(r, 3)


@njit(inline="always", **_OPTS)
def _backward_geometry(st, q0, nq, u, v):  # pragma: no cover - compiled
    """The geometry sums of :func:`_backward_splat` (sum c dx, sum c dy, sum c d2, sum c, as
    eight-lane partial sums) from its buffer slots, once the semantic loops have completed
    dL/dalpha (semantic case), with the same explicit vectors and carried row offsets; the tile
    loop reduces them with the colour sums in one transposing reduction. (An auto-vectorised
    scalar loop here summed sum c in an order that differed between a freshly compiled kernel
    and the same kernel loaded from Numba's cache: results 1e-7 apart between a first run and
    the next.)"""
    dx = _vload_run(st, S_XQ * SLOT) - u
    dy = _vload_run(st, S_YQ * SLOT + q0) - v
    zero = vfill(dx, 0.0)
    sy, sd, so = zero, zero, zero
    for j in range(0, nq, RUN_LANES):
        q = q0 + j
        c = (_vload_run(st, S_D * SLOT + q) * _vload_run(st, S_T * SLOT + q)
             - _vload_run(st, S_GRAD_TT * SLOT + q) * _vload_run(st, S_INV * SLOT + q)) \
            * _vload_run(st, S_G * SLOT + q)
        sy += c * dy
        sd += c * (dy * dy)
        so += c
        dy = dy + ROWS_PER_VECTOR
    sx = so * dx
    sd = sd + so * (dx * dx)
    return _to8(sx), _to8(sy), _to8(sd), _to8(so)


@njit(inline="always", **_OPTS)
def _geometry_grads(slot_grads, slot, sx, sy, sd, so, s, o, r):  # pragma: no cover - compiled
    """d/du, d/dv, d/dr2d, d/do of one entry from the sums of :func:`_backward_splat`:
    dalpha/du = o G 2 s (x - u), dalpha/dr2d = o G 2 s |d|^2 / r2d, dalpha/do = G."""
    scale = falloff_scale(s)
    q = (s + s) * (o * scale)
    slot_grads[slot, 0] = q * sx
    slot_grads[slot, 1] = q * sy
    slot_grads[slot, 2] = q * sd / r
    slot_grads[slot, 3] = scale * so


# ----------------------------------------------------------------------------------------------
# Tile loops
# ----------------------------------------------------------------------------------------------


@njit(**_OPTS)
def _tile_state(n_slots, dtype_like):  # pragma: no cover - compiled
    """A zeroed tile state with the pixel-centre coordinates of q (relative to the tile corner)."""
    raw = np.zeros(n_slots * SLOT + 64 // dtype_like.itemsize, dtype_like.dtype)
    skip = ((64 - raw.ctypes.data % 64) % 64) // raw.itemsize  # 64-byte aligned slots
    st = raw[skip:skip + n_slots * SLOT]
    for q in range(TILE_PIXELS):
        st[S_XQ * SLOT + q] = (q % TILE_W) + 0.5
        st[S_YQ * SLOT + q] = (q // TILE_W) + 0.5
    return st


@njit(inline="always", **_OPTS)
def _padded(r0, r1):  # pragma: no cover - compiled
    """(q0, nq) of tile rows r0 .. r1 widened to whole run vectors (ROWS_PER_VECTOR rows each)."""
    r0 = r0 & ~(ROWS_PER_VECTOR - 1)
    r1 = r1 | (ROWS_PER_VECTOR - 1)
    return r0 * TILE_W, (r1 - r0 + 1) * TILE_W


@njit(inline="always", **_OPTS)
def _box_run(tab, i, oy, r_lo, r_hi):  # pragma: no cover - compiled
    """(q0, nq) of splat i's box rows inside the tile at row oy, clipped to tile rows
    [r_lo, r_hi]; nq = 0 when none is left. No per-row tests: short runs of data-dependent
    branches per entry cost more than evaluating the odd finished row."""
    r0 = max(np.int64(tab[i, T_Y0]) - oy, r_lo)
    r1 = min(np.int64(tab[i, T_Y1]) - oy, r_hi)
    if r0 > r1:
        return 0, 0
    return _padded(r0, r1)


@njit(inline="always", **_OPTS)
def _run(tab, i, oy, row_key, key_min):  # pragma: no cover - compiled
    """(q0, nq) of splat i's rows inside the tile at row oy, trimmed to rows r with
    row_key[r] >= key_min; nq = 0 when no row is left."""
    r0 = max(np.int64(tab[i, T_Y0]) - oy, 0)
    r1 = min(np.int64(tab[i, T_Y1]) - oy, TILE_H - 1)
    while r0 <= r1 and row_key[r0] < key_min:
        r0 += 1
    while r1 >= r0 and row_key[r1] < key_min:
        r1 -= 1
    if r0 > r1:
        return 0, 0
    return _padded(r0, r1)


@njit(**_OPTS)
def _live_range(st):  # pragma: no cover - compiled
    """(first, last) tile row that still has an unfinished pixel; first > last when none has."""
    first = TILE_H
    last = -1
    for r in range(TILE_H):
        live = False
        for c in range(TILE_W):
            live |= st[S_TRANS * SLOT + r * TILE_W + c] > 0.0
        if live:
            first = min(first, r)
            last = r
    return first, last


LIVE_CHECK = 32  # entries between two updates of a tile's live rows (a power of two)


@njit(parallel=True, fastmath=_REASSOC, **_OPTS)
def forward_tiles(tab, probs, tile_start, entry_splat, entry_slot, tile_order, width, height,
                  n_tiles_x, alpha_max, alpha_min, t_min, out_colour, out_depth, out_sem,
                  out_trans, out_last, entry_hits,
                  slot_stats):  # pragma: no cover - compiled
    """Composite every tile front to back; fills the images (colour [H, W, 3], depth [H, W],
    semantics [H, W, C], transmittance and last contributor [H, W]: separate contiguous arrays,
    so that the caller's losses read them without strides) and the per-entry statistics
    (pixels reached by entry, ``entry_hits``; pixels reached and summed weight by slot, the
    columns S_HITS and S_WSUM of ``slot_stats`` [E, 2]: unwritten rows stay 0).
    ``probs`` [N, C] (class probabilities) is read only for the semantic channels."""
    n_sem = out_sem.shape[2]
    n_tiles = tile_start.shape[0] - 1
    for it in prange(n_tiles):
        t = tile_order[it]
        ox = (t % n_tiles_x) * TILE_W
        oy = (t // n_tiles_x) * TILE_H
        nx = min(TILE_W, width - ox)
        ny = min(TILE_H, height - oy)
        fox = tab.dtype.type(ox)  # int - float would promote to float64
        foy = tab.dtype.type(oy)
        st = _tile_state(N_FWD_SLOTS, tab)
        sem = np.zeros(_sem_slots(n_sem) * SLOT, tab.dtype)
        for q in range(TILE_PIXELS):
            st[S_TRANS * SLOT + q] = -1.0  # pixels outside the image start finished
            st[S_LAST * SLOT + q] = -1.0
        for r in range(ny):
            for c in range(nx):
                st[S_TRANS * SLOT + r * TILE_W + c] = 1.0
        r_lo, r_hi = _live_range(st)
        e0 = tile_start[t]
        e1 = tile_start[t + 1]
        for k in range(e1 - e0):
            if e0 + k + PREFETCH_AHEAD < e1:
                ahead = e0 + k + PREFETCH_AHEAD
                prefetch_row(tab, entry_splat[ahead])
                prefetch_row_write(slot_stats, entry_slot[ahead])
                if n_sem > 0:
                    prefetch_row(probs, entry_splat[ahead])
            e = np.uint64(e0 + k)  # unsigned indices: no wrap-around code for negative ones
            i = np.uint64(entry_splat[e])
            q0, nq = _box_run(tab, i, oy, r_lo, r_hi)
            if nq == 0:
                continue
            u = tab[i, T_U] - fox
            v = tab[i, T_V] - foy
            if n_sem > 0:  # two inlined copies with a constant flag: no masked weight stores
                hits, wsum = _forward_splat(st, q0, nq, u, v, tab[i, T_S], tab[i, T_CUT2],
                                            tab[i, T_O], alpha_max, alpha_min, t_min,
                                            tab.dtype.type(k), tab[i, T_F0], tab[i, T_F0 + 1],
                                            tab[i, T_F0 + 2], tab[i, T_F0 + 3], True)
                if hits > 0:
                    _accumulate(sem, st, q0, nq, probs, i)
            else:
                hits, wsum = _forward_splat(st, q0, nq, u, v, tab[i, T_S], tab[i, T_CUT2],
                                            tab[i, T_O], alpha_max, alpha_min, t_min,
                                            tab.dtype.type(k), tab[i, T_F0], tab[i, T_F0 + 1],
                                            tab[i, T_F0 + 2], tab[i, T_F0 + 3], False)
            entry_hits[e] = np.int32(hits)
            slot = np.uint64(entry_slot[e])
            slot_stats[slot, S_HITS] = hits  # exact: at most TILE_PIXELS
            slot_stats[slot, S_WSUM] = wsum
            if (k & (LIVE_CHECK - 1)) == LIVE_CHECK - 1:
                r_lo, r_hi = _live_range(st)
                if r_lo > r_hi:  # the tile is done
                    break
        for r in range(ny):
            for c in range(nx):
                q = r * TILE_W + c
                out_trans[oy + r, ox + c] = abs(st[S_TRANS * SLOT + q])
                out_last[oy + r, ox + c] = np.int32(st[S_LAST * SLOT + q])
                for f in range(3):
                    out_colour[oy + r, ox + c, f] = st[(S_ACC + f) * SLOT + q]
                out_depth[oy + r, ox + c] = st[(S_ACC + 3) * SLOT + q]
                for f in range(n_sem):
                    out_sem[oy + r, ox + c, f] = sem[f * SLOT + q]


@njit(inline="always", **_OPTS)
def _zero_slot(slot_grads, slot):  # pragma: no cover - compiled
    for c in range(slot_grads.shape[1]):
        slot_grads[slot, c] = 0.0


@njit(parallel=True, fastmath=_REASSOC, **_OPTS)
def backward_tiles(tab, probs, tile_start, entry_splat, entry_slot, tile_order, width, height,
                   n_tiles_x, alpha_max, alpha_min, out_trans, out_last, entry_hits, grad_colour,
                   grad_depth, grad_silhouette, grad_sem, slot_grads):  # pragma: no cover
    """Per-entry gradients [E, 4 + F] by slot: d/du, d/dv, d/dr2d, d/dopacity, d/dfeatures, from
    the gradients of the colour [H, W, 3], depth, silhouette [H, W] and semantic [H, W, C]
    images."""
    n_sem = grad_sem.shape[2]
    keep = n_sem > 0
    n_tiles = tile_start.shape[0] - 1
    for it in prange(n_tiles):
        t = tile_order[it]
        ox = (t % n_tiles_x) * TILE_W
        oy = (t // n_tiles_x) * TILE_H
        nx = min(TILE_W, width - ox)
        ny = min(TILE_H, height - oy)
        fox = tab.dtype.type(ox)
        foy = tab.dtype.type(oy)
        st = _tile_state(N_BWD_SLOTS, tab)
        sem = np.zeros(_sem_slots(n_sem) * SLOT, tab.dtype)
        sem_grad = np.zeros(_sem_slots(n_sem) * SLOT, tab.dtype)
        for q in range(TILE_PIXELS):
            st[S_TRANS * SLOT + q] = 1.0
            st[S_LAST * SLOT + q] = -1.0
        row_last = np.full(TILE_H, -1, np.int64)  # last contributing entry of each row
        for r in range(ny):
            for c in range(nx):
                q = r * TILE_W + c
                tf = out_trans[oy + r, ox + c]
                st[S_TRANS * SLOT + q] = tf
                lq = out_last[oy + r, ox + c]
                st[S_LAST * SLOT + q] = lq
                row_last[r] = max(row_last[r], lq)
                st[S_GRAD_TT * SLOT + q] = -grad_silhouette[oy + r, ox + c] * tf  # dL/dT = -dL/ds
                for f in range(3):
                    st[(S_GRAD + f) * SLOT + q] = grad_colour[oy + r, ox + c, f]
                st[(S_GRAD + 3) * SLOT + q] = grad_depth[oy + r, ox + c]
                for f in range(n_sem):
                    sem_grad[f * SLOT + q] = grad_sem[oy + r, ox + c, f]
        e0 = tile_start[t]
        k_max = row_last.max()  # entries behind every pixel's last splat drew nothing
        for k in range(k_max, -1, -1):
            e = np.uint64(e0 + k)  # unsigned indices: no wrap-around code for negative ones
            if k >= PREFETCH_AHEAD:
                prefetch_row(tab, entry_splat[e - PREFETCH_AHEAD])
                prefetch_row_write(slot_grads, entry_slot[e - PREFETCH_AHEAD])
                if keep:
                    prefetch_row(probs, entry_splat[e - PREFETCH_AHEAD])
            if entry_hits[e] == 0:  # its slot stays unwritten: _sum_chunk skips it
                continue
            i = np.uint64(entry_splat[e])
            q0, nq = _run(tab, i, oy, row_last, k)
            if nq == 0:  # does not happen (a pixel it reached has last >= k); for safety
                _zero_slot(slot_grads, entry_slot[e])
                continue
            u = tab[i, T_U] - fox
            v = tab[i, T_V] - foy
            o = tab[i, T_O]
            s = tab[i, T_S]
            vx, vy, vd, vo, v0, v1, v2, v3 = _backward_splat(
                st, q0, nq, u, v, s, tab[i, T_CUT2], o, alpha_max, alpha_min, tab.dtype.type(k),
                tab[i, T_F0], tab[i, T_F0 + 1], tab[i, T_F0 + 2], tab[i, T_F0 + 3], keep)
            slot = np.uint64(entry_slot[e])
            if keep:
                _backward_features(sem, sem_grad, st, q0, nq, probs, i, slot_grads, slot)
                vx, vy, vd, vo = _backward_geometry(st, q0, nq, u, v)
            r = vsum8(vx, vy, vd, vo, v0, v1, v2, v3)  # all eight sums in one reduction
            slot_grads[slot, N_GEOM_GRADS + 0] = vget(r, 4)
            slot_grads[slot, N_GEOM_GRADS + 1] = vget(r, 5)
            slot_grads[slot, N_GEOM_GRADS + 2] = vget(r, 6)
            slot_grads[slot, N_GEOM_GRADS + 3] = vget(r, 7)
            _geometry_grads(slot_grads, slot, vget(r, 0), vget(r, 1), vget(r, 2), vget(r, 3), s,
                            o, tab[i, T_R])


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
