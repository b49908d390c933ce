"""The forward tile loop: every tile composited front to back by one thread, splat after splat,
over the tile rows the splat's box covers (clipped to the range of rows that still have
unfinished pixels, updated every LIVE_CHECK entries).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .common import (_OPTS, _REASSOC, PREFETCH_AHEAD, ROWS_PER_VECTOR, RUN_LANES, S_HITS,
                     S_WSUM, SLOT, T_CUT2, T_F0, T_O, T_S, T_U, T_V, T_Y0, T_Y1, TILE_H,
                     TILE_PIXELS, TILE_W, prefetch_row, prefetch_row_write)
from .simd import vcount, vfill, vselect, vsum
from .tiles import (N_FWD_SLOTS, S_ACC, S_LAST, S_TRANS, S_WEIGHT, S_XQ, _add_into, _alpha,
                    _four_probs, _padded, _sem_slots, _splat_setup, _tile_state, _vload_run,
                    _vstore_run)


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
def _box_run(tab, i, oy, r_lo, r_hi):  # pragma: no cover - compiled
    """(q0, nq) of splat i's box rows inside the tile at row oy, clipped to tile rows
    [r_lo, r_hi]; nq = 0 when none is left. No per-row tests: short runs of data-dependent
    branches per entry cost more than evaluating the odd finished row."""
    r0 = max(np.int64(tab[i, T_Y0]) - oy, r_lo)
    r1 = min(np.int64(tab[i, T_Y1]) - oy, r_hi)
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
