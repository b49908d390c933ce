"""Numba CPU kernels: culling, depth sort, tile binning, forward and backward compositing.

Layout. Visible splats are sorted front to back by (depth, index) and renumbered 0..M-1 in that
order. The image is cut into TILE_W x TILE_H tiles; every (tile, splat) pair whose cutoff box
touches the tile is an *entry*; entries are grouped by tile and, inside a tile, in depth order.
A tile is composited by one thread, splat after splat, over the tile rows the splat's box covers.
Per-pixel state lives in flat per-tile arrays indexed q = row * TILE_W + column, so that the rows of
one splat form one contiguous range of q that LLVM vectorises (8 lanes with AVX2).

Gradients are written once per entry (no two threads ever write the same place) and summed per
splat afterwards in a fixed order: results are deterministic and do not depend on the number of
threads. Memory is O(entries + pixels): nothing is ever allocated per (splat, pixel) pair.

Backward, per tile, walks the entries back to front (3DGS style): the transmittance in front of a
splat is recovered as T_i = T_{i+1} / (1 - alpha_i) (alpha <= alpha_max keeps this exact enough),
and the colour of everything behind it as the running blend acc = alpha_i f_i + (1 - alpha_i) acc.

Vectorisation notes (checked with ``inspect_asm``): loops index arrays with unsigned integers (a
signed index costs a wrap-around select that stops the vectoriser), ``error_model="numpy"`` removes
the division-by-zero exit, and the reassociation flag lets sum reductions vectorise. The
exponential is a polynomial (pip's Numba has no vector ``exp``) accurate to 2.5e-7 on the only
range that matters, [-cutoff_sigma^2 / 2, 0], evaluated in a function compiled without
reassociation so that its rounding steps survive.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange, types
from numba.extending import overload

TILE_W = 16  # pixels; one row of a tile is two AVX2 vectors of float32
TILE_H = 16  # pixels
TILE_PIXELS = TILE_W * TILE_H
N_PARAMS = 6  # columns of the per-splat parameter table, see PARAM_* below
PARAM_U, PARAM_V, PARAM_S, PARAM_CUT2, PARAM_OPACITY, PARAM_RADIUS = range(N_PARAMS)
N_GEOM_GRADS = 4  # d/du, d/dv, d/dr2d, d/dopacity; feature gradients follow

_EXACT = {"contract", "nsz"}
_REASSOC = {"contract", "nsz", "reassoc"}
_OPTS = dict(cache=True, error_model="numpy", nogil=True)


@njit(fastmath=_EXACT, **_OPTS)
def fexp(x):  # pragma: no cover - compiled
    """exp(x) for x in [-5, 0] (clamped below), relative error < 2.5e-7; vectorisable."""
    x = max(x, np.float32(-5.0))
    n = np.floor(x * np.float32(1.4426950408889634) + np.float32(0.5))
    r = x - n * np.float32(0.693145751953125) - n * np.float32(1.428606765330187e-06)
    p = np.float32(1.0 / 720.0)
    p = p * r + np.float32(1.0 / 120.0)
    p = p * r + np.float32(1.0 / 24.0)
    p = p * r + np.float32(1.0 / 6.0)
    p = p * r + np.float32(0.5)
    p = p * r + np.float32(1.0)
    p = p * r + np.float32(1.0)
    # 2^n for n in {-7, ..., 0}, built from the bits of -n with selects.
    m = -n
    c = m >= np.float32(4.0)
    scale = np.float32(0.0625) if c else np.float32(1.0)
    m = m - np.float32(4.0) if c else m
    c = m >= np.float32(2.0)
    scale = scale * np.float32(0.25) if c else scale
    m = m - np.float32(2.0) if c else m
    scale = scale * np.float32(0.5) if m >= np.float32(1.0) else scale
    return p * scale


def gauss_exp(x):  # pragma: no cover - replaced by the overload below inside compiled code
    """exp(x) for the splat falloff: :func:`fexp` in float32, ``math.exp`` in float64."""
    return math.exp(x)


@overload(gauss_exp)
def _gauss_exp_impl(x):  # pragma: no cover - compiled
    if isinstance(x, types.Float) and x.bitwidth == 64:
        return lambda x: math.exp(x)  # float64 runs are for checking: exact, not vectorised
    return lambda x: fexp(x)


# ----------------------------------------------------------------------------------------------
# Culling, sorting, binning
# ----------------------------------------------------------------------------------------------


@njit(parallel=True, **_OPTS)
def cull_and_box(means2d, radii2d, opacities, depths, width, height, near, cutoff, alpha_min,
                 min_radius, params, boxes, visible):  # pragma: no cover - compiled
    """Per splat: visibility, the pixel box [x0, x1] x [y0, y1] where it can reach alpha >= alpha_min
    inside the cutoff, and the parameter table (u, v, 1 / (2 r^2), (cutoff r)^2, opacity, r)."""
    n = means2d.shape[0]
    for i in prange(n):
        u = means2d[i, 0]
        v = means2d[i, 1]
        r = radii2d[i]
        o = opacities[i]
        ok = (depths[i] > near) and (r >= min_radius) and (o >= alpha_min)
        ok = ok and math.isfinite(u) and math.isfinite(v) and math.isfinite(r)
        x0 = 0
        x1 = -1
        y0 = 0
        y1 = -1
        if ok:
            # alpha >= alpha_min needs |d|^2 <= 2 r^2 log(o / alpha_min): a tighter box for faint
            # splats; the per-pixel tests stay the exact criterion, the box only has to contain them.
            k2 = min(cutoff * cutoff, 2.0 * math.log(o / alpha_min))
            reach = r * math.sqrt(k2) * (1.0 + 1e-5) + 1e-5
            x0 = math.ceil(min(max(u - reach - 0.5, -1.0), width + 1.0))
            x1 = math.floor(min(max(u + reach - 0.5, -1.0), width + 1.0))
            y0 = math.ceil(min(max(v - reach - 0.5, -1.0), height + 1.0))
            y1 = math.floor(min(max(v + reach - 0.5, -1.0), height + 1.0))
            x0 = max(x0, 0)
            y0 = max(y0, 0)
            x1 = min(x1, width - 1)
            y1 = min(y1, height - 1)
            ok = x0 <= x1 and y0 <= y1
        visible[i] = ok
        boxes[i, 0] = x0
        boxes[i, 1] = x1
        boxes[i, 2] = y0
        boxes[i, 3] = y1
        cr = cutoff * r
        params[i, PARAM_U] = u
        params[i, PARAM_V] = v
        params[i, PARAM_S] = 1.0 / (2.0 * r * r) if ok else 0.0
        params[i, PARAM_CUT2] = cr * cr
        params[i, PARAM_OPACITY] = o
        params[i, PARAM_RADIUS] = r


@njit(**_OPTS)
def radix_argsort(keys):  # pragma: no cover - compiled
    """Stable argsort of unsigned 32-bit keys (LSD radix sort, 11-bit digits)."""
    n = keys.shape[0]
    idx = np.arange(n).astype(np.int32)
    tmp = np.empty(n, np.int32)
    count = np.empty(2049, np.int64)
    for shift in (0, 11, 22):
        count[:] = 0
        for j in range(n):
            count[((keys[idx[j]] >> shift) & 2047) + 1] += 1
        for d in range(2048):
            count[d + 1] += count[d]
        for j in range(n):
            d = (keys[idx[j]] >> shift) & 2047
            tmp[count[d]] = idx[j]
            count[d] += 1
        idx, tmp = tmp, idx
    return idx


@njit(**_OPTS)
def bin_tiles(boxes, n_tiles_x, n_tiles_y):  # pragma: no cover - compiled
    """Entries grouped by tile, in splat (= depth) order inside a tile.

    Returns tile_start [T + 1], entry_splat [E] (splat of each entry), splat_start [M + 1] and
    splat_entries [E] (the entries of each splat, tile by tile, for the gradient sums)."""
    m = boxes.shape[0]
    n_tiles = n_tiles_x * n_tiles_y
    counts = np.zeros(n_tiles + 1, np.int64)
    splat_start = np.zeros(m + 1, np.int64)
    for i in range(m):
        tx0 = boxes[i, 0] // TILE_W
        tx1 = boxes[i, 1] // TILE_W
        ty0 = boxes[i, 2] // TILE_H
        ty1 = boxes[i, 3] // TILE_H
        for ty in range(ty0, ty1 + 1):
            for tx in range(tx0, tx1 + 1):
                counts[ty * n_tiles_x + tx + 1] += 1
        splat_start[i + 1] = splat_start[i] + (tx1 - tx0 + 1) * (ty1 - ty0 + 1)
    for t in range(n_tiles):
        counts[t + 1] += counts[t]
    tile_start = counts.copy()
    n_entries = tile_start[n_tiles]
    entry_splat = np.empty(n_entries, np.int32)
    splat_entries = np.empty(n_entries, np.int64)
    for i in range(m):
        tx0 = boxes[i, 0] // TILE_W
        tx1 = boxes[i, 1] // TILE_W
        ty0 = boxes[i, 2] // TILE_H
        ty1 = boxes[i, 3] // TILE_H
        j = splat_start[i]
        for ty in range(ty0, ty1 + 1):
            for tx in range(tx0, tx1 + 1):
                t = ty * n_tiles_x + tx
                e = counts[t]
                counts[t] = e + 1
                entry_splat[e] = i
                splat_entries[j] = e
                j += 1
    return tile_start, entry_splat, splat_start, splat_entries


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
# Per-splat inner loops over one contiguous run of tile pixels [q0, q0 + nq)
# ----------------------------------------------------------------------------------------------


@njit(fastmath=_REASSOC, **_OPTS)
def _forward_splat(trans, last, weight, xq, yq, q0, nq, u, v, s, cut2, o, alpha_max, alpha_min,
                   t_min, k):  # pragma: no cover - compiled
    """Blend one splat into the tile state; returns (pixels it reached, its largest weight).

    ``trans`` holds T of live pixels and -T of finished ones (the sign is the stop flag)."""
    zero = trans.dtype.type(0.0)
    one = trans.dtype.type(1.0)
    n_hit = zero  # a float count: an integer sum would widen to int64 and halve the vector width
    w_max = zero
    b = np.uint64(q0)
    for j in range(nq):
        q = b + np.uint64(j)
        dx = xq[q] - u
        dy = yq[q] - v
        d2 = dx * dx + dy * dy
        a = min(o * gauss_exp(-d2 * s), alpha_max)
        t = trans[q]
        lq = last[q]
        ok = (d2 <= cut2) & (a >= alpha_min) & (t > zero)
        t_next = t * (one - a)
        inc = ok & (t_next >= t_min)
        stop = ok & (t_next < t_min)
        w = a * t if inc else zero
        weight[q] = w
        trans[q] = t_next if inc else (-t if stop else t)
        last[q] = k if inc else lq
        n_hit += one if inc else zero
        w_max = max(w_max, w)
    return n_hit, w_max


@njit(fastmath=_REASSOC, **_OPTS)
def _all_finished(trans):  # pragma: no cover - compiled
    live = trans.dtype.type(0.0)
    for q in range(TILE_PIXELS):
        live += trans[q] > 0.0
    return live == 0.0


@njit(fastmath=_REASSOC, **_OPTS)
def _accumulate(acc, weight, q0, nq, feats, i):  # pragma: no cover - compiled
    """acc[f] += weight * feats[i, f] over the run, for every feature channel f."""
    b = np.uint64(q0)
    for f in range(feats.shape[1]):
        fv = feats[i, f]
        base = np.uint64(f * TILE_PIXELS) + b
        for j in range(nq):
            acc[base + np.uint64(j)] += weight[b + np.uint64(j)] * fv


@njit(fastmath=_REASSOC, **_OPTS)
def _backward_alpha(trans, last, a_buf, t_buf, g_buf, d_buf, xq, yq, q0, nq, u, v, s, cut2, o,
                    alpha_max, alpha_min, k):  # pragma: no cover - compiled
    """Undo one splat (back to front): alpha, T in front of it, dalpha/dG mask; clears d_buf."""
    zero = trans.dtype.type(0.0)
    one = trans.dtype.type(1.0)
    b = np.uint64(q0)
    for j in range(nq):
        q = b + np.uint64(j)
        dx = xq[q] - u
        dy = yq[q] - v
        d2 = dx * dx + dy * dy
        g = gauss_exp(-d2 * s)
        a_raw = o * g
        a = min(a_raw, alpha_max)
        ok = (d2 <= cut2) & (a >= alpha_min) & (k <= last[q])
        a = a if ok else zero
        t = trans[q] / (one - a)
        trans[q] = t
        a_buf[q] = a
        t_buf[q] = t
        g_buf[q] = g if (ok & (a_raw <= alpha_max)) else zero
        d_buf[q] = zero


@njit(fastmath=_REASSOC, **_OPTS)
def _backward_features(acc, grad, a_buf, t_buf, d_buf, q0, nq, fv, f):  # pragma: no cover
    """One feature channel: dL/df_i (returned), the dL/dalpha share (into d_buf), blend acc."""
    one = a_buf.dtype.type(1.0)
    b = np.uint64(q0)
    base = np.uint64(f * TILE_PIXELS) + b
    g_sum = a_buf.dtype.type(0.0)
    for j in range(nq):
        q = b + np.uint64(j)
        p = base + np.uint64(j)
        a = a_buf[q]
        gr = grad[p]
        behind = acc[p]
        d_buf[q] += (fv - behind) * gr
        g_sum += a * t_buf[q] * gr
        acc[p] = a * fv + (one - a) * behind
    return g_sum


@njit(fastmath=_REASSOC, **_OPTS)
def _backward_geometry(grad_tt, a_buf, t_buf, g_buf, d_buf, xq, yq, q0, nq, u, v,
                       o):  # pragma: no cover - compiled
    """Sums of dL/dalpha * dalpha/d(...) over the run: (sum Q dx, sum Q dy, sum Q d2, sum ga G)
    with Q = dL/dalpha * o * G; zero where alpha was clamped or the pixel skipped."""
    one = a_buf.dtype.type(1.0)
    zero = a_buf.dtype.type(0.0)
    sx = zero
    sy = zero
    sd = zero
    so = zero
    b = np.uint64(q0)
    for j in range(nq):
        q = b + np.uint64(j)
        ga = d_buf[q] * t_buf[q] - grad_tt[q] / (one - a_buf[q])
        gg = ga * g_buf[q]
        qq = gg * o
        dx = xq[q] - u
        dy = yq[q] - v
        sx += qq * dx
        sy += qq * dy
        sd += qq * (dx * dx + dy * dy)
        so += gg
    return sx, sy, sd, so


# ----------------------------------------------------------------------------------------------
# Tile loops
# ----------------------------------------------------------------------------------------------


@njit(**_OPTS)
def _tile_coordinates(dtype_like):  # pragma: no cover - compiled
    """Pixel-centre coordinates (x, y) of the flat tile index q, relative to the tile corner."""
    xq = np.empty(TILE_PIXELS, dtype_like.dtype)
    yq = np.empty(TILE_PIXELS, dtype_like.dtype)
    for q in range(TILE_PIXELS):
        xq[q] = (q % TILE_W) + 0.5
        yq[q] = (q // TILE_W) + 0.5
    return xq, yq


@njit(parallel=True, **_OPTS)
def forward_tiles(params, boxes, feats, tile_start, entry_splat, tile_order, width, height,
                  n_tiles_x, alpha_max, alpha_min, t_min,
                  out_feat, out_trans, out_last, entry_hits, entry_wmax):  # pragma: no cover
    """Composite every tile front to back; fills the images and per-entry statistics."""
    n_feat = feats.shape[1]
    n_tiles = tile_start.shape[0] - 1
    xq, yq = _tile_coordinates(feats)
    for it in prange(n_tiles):
        t = tile_order[it]
        ox = (t % n_tiles_x) * TILE_W
        oy = (t // n_tiles_x) * TILE_H
        nx = min(TILE_W, width - ox)
        ny = min(TILE_H, height - oy)
        trans = np.full(TILE_PIXELS, -1.0, feats.dtype)  # pixels outside the image start finished
        last = np.full(TILE_PIXELS, -1, np.int32)
        weight = np.zeros(TILE_PIXELS, feats.dtype)
        acc = np.zeros(n_feat * TILE_PIXELS, feats.dtype)
        for r in range(ny):
            for c in range(nx):
                trans[r * TILE_W + c] = 1.0
        e0 = tile_start[t]
        e1 = tile_start[t + 1]
        for k in range(e1 - e0):
            i = entry_splat[e0 + k]
            r0 = max(boxes[i, 2] - oy, 0)
            r1 = min(boxes[i, 3] - oy, TILE_H - 1)
            q0 = r0 * TILE_W
            nq = (r1 - r0 + 1) * TILE_W
            u = params[i, PARAM_U] - ox
            v = params[i, PARAM_V] - oy
            hits, wmax = _forward_splat(trans, last, weight, xq, yq, q0, nq, u, v,
                                        params[i, PARAM_S], params[i, PARAM_CUT2],
                                        params[i, PARAM_OPACITY], alpha_max, alpha_min, t_min,
                                        np.int32(k))
            if hits > 0:
                _accumulate(acc, weight, q0, nq, feats, i)
            entry_hits[e0 + k] = np.int32(hits)
            entry_wmax[e0 + k] = wmax
            if (k & 15) == 15 and _all_finished(trans):  # then skip the tile's remaining splats
                break
        for r in range(ny):
            for c in range(nx):
                q = r * TILE_W + c
                out_trans[oy + r, ox + c] = abs(trans[q])
                out_last[oy + r, ox + c] = last[q]
                for f in range(n_feat):
                    out_feat[oy + r, ox + c, f] = acc[f * TILE_PIXELS + q]


@njit(parallel=True, **_OPTS)
def backward_tiles(params, boxes, feats, tile_start, entry_splat, tile_order, width, height,
                   n_tiles_x, alpha_max, alpha_min, out_trans, out_last, grad_feat, grad_trans,
                   entry_grads):  # pragma: no cover - compiled
    """Per-entry gradients [E, 4 + F]: d/du, d/dv, d/dr2d, d/dopacity, d/dfeatures."""
    n_feat = feats.shape[1]
    n_tiles = tile_start.shape[0] - 1
    xq, yq = _tile_coordinates(feats)
    for it in prange(n_tiles):
        t = tile_order[it]
        ox = (t % n_tiles_x) * TILE_W
        oy = (t // n_tiles_x) * TILE_H
        nx = min(TILE_W, width - ox)
        ny = min(TILE_H, height - oy)
        trans = np.ones(TILE_PIXELS, feats.dtype)
        last = np.full(TILE_PIXELS, -1, np.int32)
        grad = np.zeros(n_feat * TILE_PIXELS, feats.dtype)
        grad_tt = np.zeros(TILE_PIXELS, feats.dtype)  # dL/dT_final * T_final
        acc = np.zeros(n_feat * TILE_PIXELS, feats.dtype)
        a_buf = np.zeros(TILE_PIXELS, feats.dtype)
        t_buf = np.zeros(TILE_PIXELS, feats.dtype)
        g_buf = np.zeros(TILE_PIXELS, feats.dtype)
        d_buf = np.zeros(TILE_PIXELS, feats.dtype)
        k_max = -1
        for r in range(ny):
            for c in range(nx):
                q = r * TILE_W + c
                tf = out_trans[oy + r, ox + c]
                trans[q] = tf
                lq = out_last[oy + r, ox + c]
                last[q] = lq
                k_max = max(k_max, lq)
                grad_tt[q] = grad_trans[oy + r, ox + c] * tf
                for f in range(n_feat):
                    grad[f * TILE_PIXELS + q] = grad_feat[oy + r, ox + c, f]
        e0 = tile_start[t]
        for k in range(k_max, -1, -1):
            e = e0 + k
            i = entry_splat[e]
            r0 = max(boxes[i, 2] - oy, 0)
            r1 = min(boxes[i, 3] - oy, TILE_H - 1)
            q0 = r0 * TILE_W
            nq = (r1 - r0 + 1) * TILE_W
            u = params[i, PARAM_U] - ox
            v = params[i, PARAM_V] - oy
            o = params[i, PARAM_OPACITY]
            s = params[i, PARAM_S]
            _backward_alpha(trans, last, a_buf, t_buf, g_buf, d_buf, xq, yq, q0, nq, u, v, s,
                            params[i, PARAM_CUT2], o, alpha_max, alpha_min, np.int32(k))
            for f in range(n_feat):
                entry_grads[e, N_GEOM_GRADS + f] = _backward_features(
                    acc, grad, a_buf, t_buf, d_buf, q0, nq, feats[i, f], f)
            sx, sy, sd, so = _backward_geometry(grad_tt, a_buf, t_buf, g_buf, d_buf, xq, yq, q0,
                                                nq, u, v, o)
            two_s = 2.0 * s
            entry_grads[e, 0] = two_s * sx  # d/du: dalpha/du = alpha 2 s (x - u)
            entry_grads[e, 1] = two_s * sy
            entry_grads[e, 2] = sd * two_s / params[i, PARAM_RADIUS]  # alpha d2 / r^3
            entry_grads[e, 3] = so  # dalpha/do = G


@njit(parallel=True, **_OPTS)
def sum_entries(entry_values, splat_start, splat_entries, out):  # pragma: no cover - compiled
    """out[i] = sum of entry_values over splat i's entries, in tile order."""
    m = splat_start.shape[0] - 1
    n_col = entry_values.shape[1]
    for i in prange(m):
        for c in range(n_col):
            out[i, c] = 0.0
        for j in range(splat_start[i], splat_start[i + 1]):
            e = splat_entries[j]
            for c in range(n_col):
                out[i, c] += entry_values[e, c]


@njit(parallel=True, **_OPTS)
def reduce_stats(entry_hits, entry_wmax, splat_start, splat_entries, hits, wmax):  # pragma: no cover
    """Per-splat pixel count (sum) and largest weight (max) over its entries."""
    m = splat_start.shape[0] - 1
    for i in prange(m):
        h = 0
        w = 0.0
        for j in range(splat_start[i], splat_start[i + 1]):
            e = splat_entries[j]
            h += entry_hits[e]
            w = max(w, entry_wmax[e])
        hits[i] = h
        wmax[i] = w
