"""Float vectors for Numba kernels: LLVM vector types behind Numba intrinsics.

Numba has no vector type of its own; its auto-vectoriser picks the vector width of a loop over
memory by itself, and a loop whose trip count is not a multiple of that width ends in a scalar
remainder loop. The rasterizer's splat loops use explicit vectors instead, so that one step covers
exactly one or two tile rows. This module adds two Numba types,

- ``Vec(dtype, lanes)``: ``<lanes x float>`` or ``<lanes x double>`` (8 or 16 lanes), with
  ``+ - * /`` and unary ``-`` (also with a scalar on either side, converted to the vector's
  dtype), and comparisons (giving a ``Mask``), and
- ``Mask(lanes)``: ``<lanes x i1>``, with ``& | ^ ~``,

and functions on them, usable inside ``@njit`` code only: :func:`vload` / :func:`vstore` (eight
consecutive elements of a 1-D array) and :func:`vload16` / :func:`vstore16` (sixteen),
:func:`vfill` (a scalar in every lane), :func:`vselect`, :func:`vmin`, :func:`vsum` (a fixed
pairwise order: deterministic), :func:`vfold` (lower plus upper half), :func:`vsum8` (eight sums
at once, lane c the sum of the c-th argument), :func:`vcount`, :func:`vget` and :func:`vset`.

Element-wise operations carry LLVM's ``contract`` and ``nsz`` flags (a * b + c may become one
fused multiply-add, as in the kernels compiled with ``fastmath``); nothing is reassociated, so the
results do not depend on how the backend splits the vectors. LLVM legalises them for the machine:
a 16-lane float32 vector is one AVX-512 register, or two AVX2 registers without AVX-512.
"""

from __future__ import annotations

import operator

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic, models, overload, register_model

LANES = 8
_FLAGS = ("contract", "nsz")
_I32 = ir.IntType(32)


class Vec(types.Type):
    """Numba type of a vector of ``lanes`` values of ``dtype`` (types.float32 or float64)."""

    def __init__(self, dtype: types.Float, lanes: int = LANES):
        self.dtype = dtype
        self.lanes = lanes
        super().__init__(name=f"Vec{lanes}({dtype})")


class Mask(types.Type):
    """Numba type of a vector of ``lanes`` booleans."""

    def __init__(self, lanes: int = LANES):
        self.lanes = lanes
        super().__init__(name=f"Mask{lanes}")


def _llvm_float(dtype: types.Float) -> ir.Type:
    return ir.FloatType() if dtype.bitwidth == 32 else ir.DoubleType()


@register_model(Vec)
class _VecModel(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, ir.VectorType(_llvm_float(fe_type.dtype), fe_type.lanes))


@register_model(Mask)
class _MaskModel(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, ir.VectorType(ir.IntType(1), fe_type.lanes))


def _lane_mask(values) -> ir.Constant:
    return ir.Constant(ir.VectorType(_I32, len(values)), [ir.Constant(_I32, v) for v in values])


def _splat_value(builder, value, vec_type):
    undef = ir.Constant(vec_type, ir.Undefined)
    one = builder.insert_element(undef, value, ir.Constant(_I32, 0))
    return builder.shuffle_vector(one, undef, _lane_mask([0] * vec_type.count))


def _is_float_array(arr) -> bool:
    return isinstance(arr, types.Array) and arr.ndim == 1 and isinstance(arr.dtype, types.Float)


def _element_pointer(context, builder, arr_type, arr, index, index_type):
    ary = context.make_array(arr_type)(context, builder, arr)
    idx = context.cast(builder, index, index_type, types.intp)
    return builder.gep(ary.data, [idx], inbounds=True)


def _make_load(lanes):
    @intrinsic
    def load(typingctx, arr, start):  # pragma: no cover - compiled
        if not _is_float_array(arr) or not isinstance(start, types.Integer):
            return None
        vec = Vec(arr.dtype, lanes)

        def codegen(context, builder, sig, args):
            ptr = _element_pointer(context, builder, sig.args[0], args[0], args[1], sig.args[1])
            vptr = builder.bitcast(ptr, context.get_value_type(vec).as_pointer())
            return builder.load(vptr, align=arr.dtype.bitwidth // 8)

        return vec(arr, start), codegen

    load.__doc__ = (f"arr[start : start + {lanes}] of a contiguous 1-D float array as a vector "
                    "(no bounds check).")
    return load


def _make_store(lanes):
    @intrinsic
    def store(typingctx, arr, start, value):  # pragma: no cover - compiled
        if not _is_float_array(arr) or not isinstance(start, types.Integer):
            return None
        if not isinstance(value, Vec) or value.dtype != arr.dtype or value.lanes != lanes:
            return None

        def codegen(context, builder, sig, args):
            ptr = _element_pointer(context, builder, sig.args[0], args[0], args[1], sig.args[1])
            vptr = builder.bitcast(ptr, context.get_value_type(sig.args[2]).as_pointer())
            builder.store(args[2], vptr, align=arr.dtype.bitwidth // 8)
            return context.get_dummy_value()

        return types.void(arr, start, value), codegen

    store.__doc__ = f"arr[start : start + {lanes}] = value (no bounds check)."
    return store


vload = _make_load(LANES)
vstore = _make_store(LANES)
vload16 = _make_load(16)
vstore16 = _make_store(16)


@intrinsic
def vfill(typingctx, like, value):  # pragma: no cover - compiled
    """``value`` (any number) converted to the dtype of the vector ``like``, in every lane."""
    if not isinstance(like, Vec) or not isinstance(value, (types.Float, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        scalar = context.cast(builder, args[1], sig.args[1], like.dtype)
        return _splat_value(builder, scalar, context.get_value_type(like))

    return like(like, value), codegen


def _binary(kind, emit, result=lambda a: a):
    """An intrinsic of two operands of the same ``kind`` (Vec or Mask) and type, emitting
    ``emit(builder, a, b)``; its type is ``result(type of a)``."""
    @intrinsic
    def impl(typingctx, a, b):  # pragma: no cover - compiled
        if not isinstance(a, kind) or a != b:
            return None

        def codegen(context, builder, sig, args):
            return emit(builder, args[0], args[1])

        return result(a)(a, b), codegen

    return impl


def _vector_binary(emit):
    return _binary(Vec, emit)


_vadd = _vector_binary(lambda b, x, y: b.fadd(x, y, flags=_FLAGS))
_vsub = _vector_binary(lambda b, x, y: b.fsub(x, y, flags=_FLAGS))
_vmul = _vector_binary(lambda b, x, y: b.fmul(x, y, flags=_FLAGS))
_vdiv = _vector_binary(lambda b, x, y: b.fdiv(x, y, flags=_FLAGS))
vmin = _vector_binary(lambda b, x, y: b.select(b.fcmp_ordered("<", x, y), x, y))
vmin.__doc__ = "Lane-wise minimum (the second operand where either is NaN)."


def _register_arithmetic(ops, vector_op):
    for op in ops:
        @overload(op)
        def _overload(a, b):  # pragma: no cover - typing
            if isinstance(a, Vec) and isinstance(b, Vec) and a == b:
                return lambda a, b: vector_op(a, b)
            if isinstance(a, Vec) and isinstance(b, types.Number):
                return lambda a, b: vector_op(a, vfill(a, b))
            if isinstance(a, types.Number) and isinstance(b, Vec):
                return lambda a, b: vector_op(vfill(b, a), b)
            return None


_register_arithmetic((operator.add, operator.iadd), _vadd)
_register_arithmetic((operator.sub, operator.isub), _vsub)
_register_arithmetic((operator.mul, operator.imul), _vmul)
_register_arithmetic((operator.truediv, operator.itruediv), _vdiv)


def _register_unary(op, kind, emit):
    """``op`` (a unary operator) on one operand of ``kind`` (Vec or Mask): ``emit(builder, a)``,
    of the operand's type."""
    @intrinsic
    def impl(typingctx, a):  # pragma: no cover - compiled
        if not isinstance(a, kind):
            return None

        def codegen(context, builder, sig, args):
            return emit(builder, args[0])

        return a(a), codegen

    @overload(op)
    def _overload(a):  # pragma: no cover - typing
        if isinstance(a, kind):
            return lambda a: impl(a)
        return None


_register_unary(operator.neg, Vec, lambda b, x: b.fneg(x))


def _vector_compare(symbol):
    return _binary(Vec, lambda b, x, y: b.fcmp_ordered(symbol, x, y), lambda a: Mask(a.lanes))


for _op, _symbol in ((operator.lt, "<"), (operator.le, "<="), (operator.gt, ">"),
                     (operator.ge, ">=")):
    _register_arithmetic((_op,), _vector_compare(_symbol))


def _mask_binary(emit):
    return _binary(Mask, emit)


def _register_mask(op, mask_op):
    @overload(op)
    def _overload(a, b):  # pragma: no cover - typing
        if isinstance(a, Mask) and isinstance(b, Mask):
            return lambda a, b: mask_op(a, b)
        return None


_register_mask(operator.and_, _mask_binary(lambda b, x, y: b.and_(x, y)))
_register_mask(operator.or_, _mask_binary(lambda b, x, y: b.or_(x, y)))
_register_mask(operator.xor, _mask_binary(lambda b, x, y: b.xor(x, y)))


def _mask_not(builder, mask):
    bit = ir.IntType(1)
    lanes = mask.type.count
    return builder.xor(mask, ir.Constant(ir.VectorType(bit, lanes), [ir.Constant(bit, 1)] * lanes))


_register_unary(operator.invert, Mask, _mask_not)


@intrinsic
def vselect(typingctx, mask, a, b):  # pragma: no cover - compiled
    """Lane-wise ``a if mask else b``."""
    if not isinstance(mask, Mask) or not isinstance(a, Vec) or a != b or mask.lanes != a.lanes:
        return None

    def codegen(context, builder, sig, args):
        return builder.select(args[0], args[1], args[2])

    return a(mask, a, b), codegen


def _halve(builder, value, width):
    """(low half, high half) of a vector of ``width`` lanes."""
    lo = builder.shuffle_vector(value, value, _lane_mask(range(width // 2)))
    hi = builder.shuffle_vector(value, value, _lane_mask(range(width // 2, width)))
    return lo, hi


@intrinsic
def vsum(typingctx, a):  # pragma: no cover - compiled
    """Sum of the lanes, as ((l0 + l4) + (l2 + l6)) + ((l1 + l5) + (l3 + l7)): a fixed order."""
    if not isinstance(a, Vec):
        return None

    def codegen(context, builder, sig, args):
        value = args[0]
        width = a.lanes
        while width > 1:
            lo, hi = _halve(builder, value, width)
            value = builder.fadd(lo, hi)
            width //= 2
        return builder.extract_element(value, ir.Constant(_I32, 0))

    return a.dtype(a), codegen


@intrinsic
def vsum8(typingctx, a0, a1, a2, a3, a4, a5, a6, a7):  # pragma: no cover - compiled
    """A vector whose lane c is the sum of the lanes of argument c: a transposing reduction of
    twelve shuffles and seven additions instead of eight reductions. Every sum is taken in the
    same fixed order (pairs of neighbouring lanes, then pairs of pairs, then the two halves)."""
    vecs = (a0, a1, a2, a3, a4, a5, a6, a7)
    if not isinstance(a0, Vec) or a0.lanes != LANES or any(v != a0 for v in vecs):
        return None

    def codegen(context, builder, sig, args):
        def pair_sum(x, y, step):
            # lanes of x and y interleaved in blocks of `step`, then neighbouring blocks added
            even, odd = [], []
            for base in range(0, LANES, 2 * step):
                even += [base + j for j in range(step)] + [LANES + base + j for j in range(step)]
                odd += ([base + step + j for j in range(step)]
                        + [LANES + base + step + j for j in range(step)])
            return builder.fadd(builder.shuffle_vector(x, y, _lane_mask(even)),
                                builder.shuffle_vector(x, y, _lane_mask(odd)))

        level = list(args)
        step = 1
        while len(level) > 1:
            level = [pair_sum(level[j], level[j + 1], step) for j in range(0, len(level), 2)]
            step *= 2
        return level[0]

    return a0(*vecs), codegen


@intrinsic
def vcount(typingctx, mask):  # pragma: no cover - compiled
    """Number of set lanes (an int64)."""
    if not isinstance(mask, Mask):
        return None

    def codegen(context, builder, sig, args):
        bits = builder.bitcast(args[0], ir.IntType(mask.lanes))
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.IntType(mask.lanes), [ir.IntType(mask.lanes)]),
            f"llvm.ctpop.i{mask.lanes}")
        return builder.zext(builder.call(fn, [bits]), ir.IntType(64))

    return types.int64(mask), codegen


@intrinsic
def vget(typingctx, a, lane):  # pragma: no cover - compiled
    """Lane ``lane`` of a vector."""
    if not isinstance(a, Vec) or not isinstance(lane, types.Integer):
        return None

    def codegen(context, builder, sig, args):
        idx = context.cast(builder, args[1], sig.args[1], types.int32)
        return builder.extract_element(args[0], idx)

    return a.dtype(a, lane), codegen


@intrinsic
def vset(typingctx, a, lane, value):  # pragma: no cover - compiled
    """A copy of ``a`` with lane ``lane`` set to ``value``."""
    if not isinstance(a, Vec) or not isinstance(lane, types.Integer):
        return None
    if not isinstance(value, (types.Float, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        idx = context.cast(builder, args[1], sig.args[1], types.int32)
        scalar = context.cast(builder, args[2], sig.args[2], a.dtype)
        return builder.insert_element(args[0], scalar, idx)

    return a(a, lane, value), codegen


@intrinsic
def vfold(typingctx, a):  # pragma: no cover - compiled
    """The lower half of a vector plus its upper half: a vector of half the lanes."""
    if not isinstance(a, Vec) or a.lanes < 2:
        return None
    half = Vec(a.dtype, a.lanes // 2)

    def codegen(context, builder, sig, args):
        lo, hi = _halve(builder, args[0], a.lanes)
        return builder.fadd(lo, hi)

    return half(a), codegen


def host_has_avx512() -> bool:
    """Whether Numba compiles for a CPU with AVX-512F and VL (16 float32 lanes per register): the
    host's features, or those of NUMBA_CPU_FEATURES where that is set."""
    from llvmlite import binding
    from numba.core import config

    if config.CPU_FEATURES is not None:
        flags = set(config.CPU_FEATURES.split(","))
        return "+avx512f" in flags and "+avx512vl" in flags
    if config.CPU_NAME is not None and config.CPU_NAME != "host":
        return False  # a named (portable) target: do not assume AVX-512
    features = binding.get_host_cpu_features()
    return bool(features.get("avx512f", False)) and bool(features.get("avx512vl", False))
