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
caller keeps i + 7 inside the array); lane(v, i): word i of v as a uint64. For the vector-strided
rows of the temporal-blocking tiles (kernels.tile_life): ghost_left / ghost_right (a lane shift
and a one-bit rotation, two instructions) and transpose8 (an 8 x 8 block of words, 24 shuffles).
prefetch_read / prefetch_write: software prefetch of a cache line (llvm.prefetch) for the sweep of a
lattice beyond the caches.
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


_I32x8 = ir.VectorType(ir.IntType(32), LANES)


def _shuffle(builder, a, b, mask):
    """Lanes of the concatenation (a, b) picked by mask (0-7: a's, 8-15: b's)."""
    return builder.shuffle_vector(a, b, ir.Constant(_I32x8, mask))


def _rotate(builder, v, left):
    one, s63 = ir.Constant(_VT, [1] * LANES), ir.Constant(_VT, [63] * LANES)
    if left:
        return builder.or_(builder.shl(v, one), builder.lshr(v, s63))
    return builder.or_(builder.lshr(v, one), builder.shl(v, s63))


@intrinsic
def ghost_left(typingctx, v):
    """(rotl(v[7], 1), v[0], ..., v[6]): lane l holds the left neighbours of lane l + 1's cells
    (and, rotated a bit, of lane 0's), the left ghost of a vector-strided row whose last vector is v."""
    def codegen(context, builder, sig, args):
        return _shuffle(builder, args[0], _rotate(builder, args[0], True), [15, 0, 1, 2, 3, 4, 5, 6])
    return u64x8(v), codegen


@intrinsic
def ghost_right(typingctx, v):
    """(v[1], ..., v[7], rotr(v[0], 1)): the right ghost of a vector-strided row whose first vector is v."""
    def codegen(context, builder, sig, args):
        return _shuffle(builder, args[0], _rotate(builder, args[0], False), [1, 2, 3, 4, 5, 6, 7, 8])
    return u64x8(v), codegen


@intrinsic
def transpose8(typingctx, src, s0, ss, dst, d0, ds):
    """dst[d0 + j ds + i] = src[s0 + i ss + j] for i, j < 8 (1-D uint64 arrays, uint64 offsets and
    strides): eight loads, the 8 x 8 block transposed in registers (pairs of words, then of 128-
    and 256-bit halves: 24 shuffles), eight stores."""
    def codegen(context, builder, sig, args):
        sa, off, ss_, da, doff, ds_ = args
        rows = []
        for _ in range(LANES):
            rows.append(builder.load(_address(context, builder, sig.args[0], sa, off), align=8))
            off = builder.add(off, ss_)
        even, odd = [0, 8, 2, 10, 4, 12, 6, 14], [1, 9, 3, 11, 5, 13, 7, 15]
        a = []
        for i in range(0, LANES, 2):
            a += [_shuffle(builder, rows[i], rows[i + 1], even), _shuffle(builder, rows[i], rows[i + 1], odd)]
        lo, hi = [0, 1, 8, 9, 4, 5, 12, 13], [2, 3, 10, 11, 6, 7, 14, 15]
        b = [None] * LANES
        for g in (0, 4):
            b[g], b[g + 1] = _shuffle(builder, a[g], a[g + 2], lo), _shuffle(builder, a[g + 1], a[g + 3], lo)
            b[g + 2], b[g + 3] = _shuffle(builder, a[g], a[g + 2], hi), _shuffle(builder, a[g + 1], a[g + 3], hi)
        for j in range(LANES):
            half = [0, 1, 2, 3, 8, 9, 10, 11] if j < 4 else [4, 5, 6, 7, 12, 13, 14, 15]
            out = _shuffle(builder, b[j % 4], b[j % 4 + 4], half)
            builder.store(out, _address(context, builder, sig.args[3], da, doff), align=8)
            doff = builder.add(doff, ds_)
        return context.get_dummy_value()
    return types.none(src, s0, ss, dst, d0, ds), codegen


def _prefetch(write: int):
    @intrinsic
    def prefetch(typingctx, arr, idx):
        def codegen(context, builder, sig, args):
            i8p = ir.IntType(8).as_pointer()
            fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(
                ir.VoidType(), [i8p] + [ir.IntType(32)] * 3), "llvm.prefetch.p0i8")
            ptr = builder.bitcast(_element(context, builder, sig.args[0], *args), i8p)
            # (address, read 0 / write 1, locality 3: into L1, data cache 1)
            builder.call(fn, [ptr] + [ir.Constant(ir.IntType(32), c) for c in (write, 3, 1)])
            return context.get_dummy_value()
        return types.none(arr, idx), codegen
    return prefetch


# prefetch_read(arr, i) / prefetch_write(arr, i): a hint to bring the cache line of arr[i] into L1,
# for reading (prefetcht0) or for writing (prefetchw); never faults, whatever i
prefetch_read, prefetch_write = _prefetch(0), _prefetch(1)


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
