"""Constants and inline helpers shared by the kernel families of :mod:`steps.raster.numba`: the
tile size and the layout of the per-splat table and the per-entry outputs, the compile options,
the float32 falloff (:func:`fexp`, :func:`falloff`), the prefetch intrinsics and the splat chunk
of the per-splat passes.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic, overload

from .simd import LANES, Vec, host_has_avx512, vget, vset


TILE_W = LANES  # pixels: one tile row is one eight-lane vector
TILE_H = 32  # pixels
TILE_PIXELS = TILE_W * TILE_H
# Tile rows per vector in the splat loops: two (16 float32 lanes, one AVX-512 register) where the
# machine has AVX-512, else one. A splat's run of rows is padded to whole vectors; the padding
# rows change nothing (see the package docstring).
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

_REASSOC = {"contract", "nsz", "reassoc"}  # the tile loops' fastmath flags
_OPTS = dict(cache=True, error_model="numpy", nogil=True)
_OPTS_IEEE = dict(cache=True, error_model="numpy", nogil=True)  # no fastmath: IEEE rounding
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


PROJECT_CHUNK = 4096  # splats per chunk of project_and_cull: its temporaries stay in cache


def n_project_chunks(n):
    """The number of splat chunks of project_and_cull (and of the binning's counts)."""
    return (n + PROJECT_CHUNK - 1) // PROJECT_CHUNK
