"""u64x8: eight 64-bit words as ONE vector value inside numba-compiled code (explicit SIMD for the
bit-packed Life kernel, partival.reference.automata.kernels; chapter 10.3.3: a cellular automaton
as "an extreme form of a SIMD parallel computer").

Why explicit vectors: numba's loop vectoriser works on one innermost loop over contiguous words.
The fastest Life sweep goes down the rows instead, keeping the row sums of the rows above, at
and below a row in registers from one row to the next (each row loaded and summed once), which
no auto-vectoriser does; and it guards every short row with run-time alias checks (a 1024-column
row is 16 words). A u64x8 is an LLVM <8 x i64> value: loads and stores of eight consecutive
words, bitwise & | ^ ~ between vectors, and one lane read out. LLVM lowers it to whatever the
CPU has: one 512-bit register (AVX-512, where it also fuses pairs of bitwise ops into vpternlogq),
two 256-bit ones (AVX2), four 128-bit ones (SSE, NEON). The same inline functions of the kernel
(its full adders and the B3/S23 formula) then run on scalars and on vectors alike.

vload/vstore: words i .. i + 7 of a 1-D uint64 array (any alignment; no bounds check: the
caller keeps i + 7 inside the array); lane(v, i): word i of v as a uint64.
"""
from __future__ import annotations

import operator

from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic, models, overload, register_model

LANES = 8
_VT = ir.VectorType(ir.IntType(64), LANES)


class U64x8(types.Type):
    def __init__(self):
        super().__init__(name="u64x8")


u64x8 = U64x8()


@register_model(U64x8)
class _U64x8Model(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, _VT)


def _element(context, builder, aty, arr, idx):
    """Pointer to arr[idx] (1-D array of type aty)."""
    return builder.gep(context.make_array(aty)(context, builder, arr).data, [idx])


def _address(context, builder, aty, arr, idx):
    """arr[idx] as a pointer to eight words."""
    return builder.bitcast(_element(context, builder, aty, arr, idx), _VT.as_pointer())


@intrinsic
def vload(typingctx, arr, idx):
    """arr[idx : idx + 8] as one vector (8-byte alignment assumed, no more)."""
    def codegen(context, builder, sig, args):
        return builder.load(_address(context, builder, sig.args[0], *args), align=8)
    return u64x8(arr, idx), codegen


@intrinsic
def vstore(typingctx, arr, idx, v):
    """arr[idx : idx + 8] = v."""
    def codegen(context, builder, sig, args):
        builder.store(args[2], _address(context, builder, sig.args[0], args[0], args[1]), align=8)
        return context.get_dummy_value()
    return types.none(arr, idx, v), codegen


@intrinsic
def lane(typingctx, v, i):
    """Word i of v."""
    def codegen(context, builder, sig, args):
        return builder.extract_element(args[0], args[1])
    return types.uint64(v, i), codegen


def _bitwise(name):
    @intrinsic
    def op(typingctx, a, b):
        def codegen(context, builder, sig, args):
            return getattr(builder, name)(*args)
        return u64x8(a, b), codegen
    return op


@intrinsic
def _invert(typingctx, a):
    def codegen(context, builder, sig, args):
        return builder.not_(args[0])
    return u64x8(a), codegen


def _overload_binary(op, impl):
    @overload(op)
    def _ov(a, b):
        if a is u64x8 and b is u64x8:
            return lambda a, b: impl(a, b)


for _op, _name in ((operator.and_, "and_"), (operator.or_, "or_"), (operator.xor, "xor")):
    _overload_binary(_op, _bitwise(_name))


@overload(operator.invert)
def _ov_invert(a):
    if a is u64x8:
        return lambda a: _invert(a)


# --- a barrier between threads inside compiled code ---------------------------------------------

@intrinsic
def load_acquire(typingctx, arr, idx):
    """arr[idx] (1-D uint64) read with acquire ordering: what the writer stored before its
    matching store_release is visible after this load sees that store."""
    def codegen(context, builder, sig, args):
        return builder.load_atomic(_element(context, builder, sig.args[0], *args), "acquire", 8)
    return types.uint64(arr, idx), codegen


@intrinsic
def store_release(typingctx, arr, idx, value):
    """arr[idx] = value with release ordering (every store before it is visible first)."""
    def codegen(context, builder, sig, args):
        builder.store_atomic(args[2], _element(context, builder, sig.args[0], args[0], args[1]), "release", 8)
        return context.get_dummy_value()
    return types.none(arr, idx, value), codegen


def _find_sched_yield() -> bool:
    """Register POSIX sched_yield with LLVM's symbol table (compiled code calls it by name, so
    it stays cacheable); False where the C library has none (the barrier then only spins)."""
    import ctypes

    import llvmlite.binding as llvm
    try:
        fn = ctypes.CDLL(None).sched_yield
    except (OSError, AttributeError, TypeError):
        return False
    llvm.add_symbol("sched_yield", ctypes.cast(fn, ctypes.c_void_p).value)
    return True


_HAS_YIELD = _find_sched_yield()


@intrinsic
def sched_yield(typingctx):
    """sched_yield(): give the core to another runnable thread (a no-op without it)."""
    def codegen(context, builder, sig, args):
        if _HAS_YIELD:
            fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(32), []), "sched_yield")
            builder.call(fn, [])
        return context.get_dummy_value()
    return types.none(), codegen
