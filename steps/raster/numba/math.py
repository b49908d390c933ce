"""Activations of the Numba projection (exp, sigmoid, log-sigmoid, class softmax), vectorisable.

pip's Numba has no vector math library, so ``math.exp`` in a loop is one libm call per element
and keeps LLVM from vectorising the loop. float32 therefore uses a polynomial with a branch-free
range reduction (:func:`exp32`), within one unit in the last place of the exact value (0.97
at most on [-87, 88]; a test holds it below 1 against float64 NumPy); float64, used for
checking, calls ``math.exp`` and ``math.log1p``. The reference computes the same activations
with PyTorch's ops: in float32 the two may differ in the last bit (one value in ten for exp on
[-87, 88]), far below the tests' tolerances.

Conventions at the ends of the range (float32): exp(x) is 0 below -87 (exp(-87) = 1.6e-38, the
subnormal tail is flushed) and inf above 88 (exp(88) = 1.7e38: radii above that are treated as
non-finite and culled); NaN stays NaN.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic, overload

_OPTS = dict(cache=True, error_model="numpy", nogil=True)  # IEEE arithmetic: no fastmath

_LOG2E = 1.4426950408889634
# ln 2 split in two (Cody and Waite): k * _LN2_HI is exact in float32 for |k| < 2^9
_LN2_HI = 0.693359375
_LN2_LO = -2.12194440e-4
# Minimax coefficients of (exp(r) - 1 - r) / r^2 on |r| <= ln(2) / 2 (those of the Cephes
# library's expf, a standard choice)
_P0 = 5.0000001201e-1
_P1 = 1.6666665459e-1
_P2 = 4.1665795894e-2
_P3 = 8.3334519073e-3
_P4 = 1.3981999507e-3
_P5 = 1.9875691500e-4
EXP32_MIN = -87.0  # exp32 is 0 below
EXP32_MAX = 88.0  # and inf above


@intrinsic
def _bits_as_float32(typingctx, bits):  # pragma: no cover - compiled
    """The float32 whose bit pattern is the low 32 bits of the integer ``bits`` (Numba widens
    int32 arithmetic to int64)."""
    if not isinstance(bits, types.Integer):
        return None

    def codegen(context, builder, sig, args):
        low = builder.trunc(args[0], ir.IntType(32)) if bits.bitwidth > 32 else args[0]
        return builder.bitcast(low, ir.FloatType())

    return types.float32(bits), codegen


@njit(inline="always", **_OPTS)
def exp32(x):  # pragma: no cover - compiled
    """exp(x) of a float32 scalar, branch-free (LLVM vectorises loops around it): x = k ln 2 + r
    with |r| <= ln(2) / 2, exp(r) by a degree-7 polynomial, 2^k by building the float's bits."""
    f = np.float32
    xc = min(max(x, f(EXP32_MIN)), f(EXP32_MAX))  # NaN becomes a bound here; restored below
    k = np.floor(xc * f(_LOG2E) + f(0.5))
    r = (xc - k * f(_LN2_HI)) - k * f(_LN2_LO)
    r2 = r * r
    p = ((((f(_P5) * r + f(_P4)) * r + f(_P3)) * r + f(_P2)) * r + f(_P1)) * r + f(_P0)
    y = (p * r2 + r + f(1.0)) * _bits_as_float32((np.int32(k) + np.int32(127)) << np.int32(23))
    y = f(0.0) if x < f(EXP32_MIN) else y
    y = f(np.inf) if x > f(EXP32_MAX) else y
    return x if x != x else y


def act_exp(x):  # pragma: no cover - replaced by the overload below
    """exp(x) in the dtype of x: :func:`exp32` for float32, ``math.exp`` for float64."""
    return math.exp(x)


@overload(act_exp)
def _act_exp_impl(x):  # pragma: no cover - compiled
    if x == types.float32:
        return lambda x: exp32(x)
    return lambda x: math.exp(x)


def log1p_unit(y):  # pragma: no cover - replaced by the overload below
    """log(1 + y) for 0 <= y <= 1 in the dtype of y: ``math.log1p`` in float64; in float32
    2 atanh(s) with s = y / (2 + y) <= 1/3, by its series up to s^11 (truncation error below
    1e-7, the same order as float32's rounding)."""
    return math.log1p(y)


@overload(log1p_unit)
def _log1p_unit_impl(y):  # pragma: no cover - compiled
    if y == types.float64:
        return lambda y: math.log1p(y)
    f = np.float32

    def series(y):
        s = y / (f(2.0) + y)
        s2 = s * s
        p = f(1.0 / 9.0) + s2 * f(1.0 / 11.0)
        p = f(1.0 / 7.0) + s2 * p
        p = f(0.2) + s2 * p
        p = f(1.0 / 3.0) + s2 * p
        return f(2.0) * s * (f(1.0) + s2 * p)
    return series


def sigmoid(logit):  # pragma: no cover - replaced by the overload below
    """1 / (1 + exp(-logit)) in the dtype of ``logit``."""
    return 1.0 / (1.0 + math.exp(-logit))


@overload(sigmoid)
def _sigmoid_impl(logit):  # pragma: no cover - compiled
    one = np.float32(1.0) if logit == types.float32 else 1.0
    return lambda logit: one / (one + act_exp(-logit))


def log_sigmoid(logit):  # pragma: no cover - replaced by the overload below
    """log(sigmoid(logit)) = min(logit, 0) - log(1 + exp(-|logit|)) in the dtype of ``logit``:
    the log of the opacity from the logit (in float32 within 5e-7 absolutely and 3e-7
    relatively)."""
    return min(logit, 0.0) - math.log1p(math.exp(-abs(logit)))


@overload(log_sigmoid)
def _log_sigmoid_impl(logit):  # pragma: no cover - compiled
    zero = np.float32(0.0) if logit == types.float32 else 0.0

    def impl(logit):
        negative = logit if logit < zero else zero
        return negative - log1p_unit(act_exp(-abs(logit)))
    return impl


@njit(**_OPTS)
def softmax_rows(logits, i0, i1, probs):  # pragma: no cover - compiled
    """probs[i] = softmax(logits[i]) = exp(l - max l) / sum exp(l - max l) for the rows
    i0 .. i1 - 1 of logits [N, C] (C >= 1, i0 < i1; a NaN in a row makes the row NaN, as in
    PyTorch).

    A row of a few classes is too short a loop to vectorise, so the rows are copied into a
    transposed buffer [C, i1 - i0] and the passes over it (maximum, exponentials and their sums)
    run down its columns, many rows per vector; the results are written back row by row times
    the reciprocal of the row's sum. (PyTorch's ``softmax`` over a last dimension of 7 took
    27 ms for 500k rows on the 2-core machine, one short reduction per row; this takes 5.6 ms on
    one thread, of which 3.6 ms are the two transpositions.)"""
    n_c = logits.shape[1]
    m = i1 - i0
    a = np.uint64(i0)
    rows = np.uint64(m)
    n_cols = np.uint64(n_c)
    buf = np.empty((n_c, m), logits.dtype)
    top = np.empty(m, logits.dtype)
    total = np.zeros(m, logits.dtype)
    for r in range(rows):  # contiguous reads, scattered writes into the buffer
        for c in range(n_cols):
            buf[c, r] = logits[a + r, c]
    for r in range(rows):
        top[r] = buf[0, r]
    for c in range(n_cols):
        for r in range(rows):
            x = buf[c, r]
            top[r] = x if x > top[r] else top[r]  # a NaN never replaces the maximum ...
    for c in range(n_cols):
        for r in range(rows):
            e = act_exp(buf[c, r] - top[r])  # ... but makes its own exp, and so the sum, NaN
            buf[c, r] = e
            total[r] += e
    for r in range(rows):
        total[r] = logits.dtype.type(1.0) / total[r]
    for r in range(rows):
        for c in range(n_cols):
            probs[a + r, c] = buf[c, r] * total[r]
