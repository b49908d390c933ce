"""The per-pixel state of one tile, shared by the forward and backward tile loops
(:mod:`steps.raster.numba.forward`, :mod:`steps.raster.numba.backward`), and the per-splat
setup and alpha of one run of tile pixels [q0, q0 + nq).

A tile's per-pixel state is one flat array of slots of SLOT >= TILE_PIXELS values each (the slot
numbers below), so that every access is st[slot * SLOT + q]: LLVM then proves the accesses of one
loop independent (constant distances of at least a vector) and needs no runtime alias checks.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .common import (_EXP_SHIFT, _OPTS, N_BASE, ROWS_PER_VECTOR, SLOT, TILE_PIXELS, TILE_W,
                     falloff, falloff_scale)
from .simd import vfill, vfold, vload, vload16, vmin, vstore, vstore16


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
def _to8(x):  # pragma: no cover - compiled
    """A run vector summed down to eight lanes (for :func:`vsum8`)."""
    if ROWS_PER_VECTOR == 2:
        return vfold(x)
    return x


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
