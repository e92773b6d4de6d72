"""partival.reference.automata.simd: eight uint64 words as one vector in numba -- loads, stores,
one lane, and the bitwise operators, equal to numpy's on the same words."""
import numba as nb
import numpy as np

from partival.reference.automata.simd import lane, vload, vstore


@nb.njit
def _ops(a, out, i):
    x, y, z = vload(a, i), vload(a, i + 8), vload(a, i + 16)
    vstore(out, 0, x & y)
    vstore(out, 8, x | y)
    vstore(out, 16, x ^ y)
    vstore(out, 24, ~x)
    vstore(out, 32, (x & ~y) | (z ^ (x | y)))  # nested, as the kernels write them
    return lane(x, 0), lane(x, 7)


def test_vector_words_equal_numpy_at_any_offset():
    a = np.random.default_rng(3).integers(0, 2 ** 63, 64, dtype=np.int64).astype(np.uint64) * np.uint64(3)
    out = np.zeros(40, np.uint64)
    for i in (0, 1, 5, 8, 37):  # unaligned starts too
        first, last = _ops(a, out, i)
        x, y, z = a[i:i + 8], a[i + 8:i + 16], a[i + 16:i + 24]
        assert np.array_equal(out[:8], x & y) and np.array_equal(out[8:16], x | y)
        assert np.array_equal(out[16:24], x ^ y) and np.array_equal(out[24:32], ~x)
        assert np.array_equal(out[32:40], (x & ~y) | (z ^ (x | y)))
        assert (first, last) == (a[i], a[i + 7])
