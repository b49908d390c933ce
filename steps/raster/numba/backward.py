"""The backward tile loop: per tile, the entries back to front (3DGS style), one gradient row
per entry written to its slot.

The transmittance in front of a splat is recovered as T_i = T_{i+1} / (1 - alpha_i)
(alpha <= alpha_max keeps this exact enough). The gradient needs the blend B_f of everything
behind the splat only through sum_f (f_i - B_f) g_f (g = dL/dout of the pixel), so one value per
pixel, bg = sum_f B_f g_f, is kept and updated as bg <- bg + alpha_i (sum_f f_i g_f - bg) (the
running blend B_f <- alpha_i f_i + (1 - alpha_i) B_f, weighted by g), instead of one blend per
channel. Entries that drew nothing in the forward pass are skipped.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .common import (_OPTS, _REASSOC, N_BASE, N_GEOM_GRADS, PREFETCH_AHEAD, RUN_LANES,
                     ROWS_PER_VECTOR, SLOT, T_CUT2, T_F0, T_O, T_R, T_S, T_U, T_V, T_Y0, T_Y1,
                     TILE_H, TILE_PIXELS, TILE_W, falloff_scale, prefetch_row, prefetch_row_write)
from .simd import vfill, vget, vselect, vsum8
from .tiles import (N_BWD_SLOTS, S_A, S_BG, S_D, S_G, S_GRAD, S_GRAD_TT, S_INV, S_LAST, S_T,
                    S_TRANS, S_XQ, S_YQ, _add_into, _alpha, _four_probs, _padded, _sem_slots,
                    _splat_setup, _tile_state, _to8, _vload_run, _vstore_run)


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
