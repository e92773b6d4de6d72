"""partival.reference.automata.simd: eight uint64 words as one vector in numba -- loads, stores,
one lane, the bitwise operators, the ghost vectors and the 8 x 8 transpose, equal to numpy's on
the same words."""
import numba as nb
import numpy as np

from partival.reference.automata.simd import ghost_left, ghost_right, lane, transpose8, vload, vstore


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


@nb.njit
def _ghosts(a, out):
    vstore(out, 0, ghost_left(vload(a, 0)))
    vstore(out, 8, ghost_right(vload(a, 0)))


@nb.njit
def _transpose(src, s0, ss, dst, d0, ds):
    transpose8(src, np.uint64(s0), np.uint64(ss), dst, np.uint64(d0), np.uint64(ds))


def test_ghost_vectors_shift_the_lanes_and_rotate_the_word_that_wraps():
    a = np.random.default_rng(5).integers(0, 2 ** 63, 8, dtype=np.int64).astype(np.uint64) * np.uint64(3)
    out = np.zeros(16, np.uint64)
    _ghosts(a, out)
    one, s63 = np.uint64(1), np.uint64(63)
    assert np.array_equal(out[1:8], a[:7]) and out[0] == (a[7] << one) | (a[7] >> s63)
    assert np.array_equal(out[8:15], a[1:]) and out[15] == (a[0] >> one) | (a[0] << s63)


def test_transpose8_at_any_offsets_and_strides():
    rng = np.random.default_rng(6)
    src = rng.integers(0, 2 ** 63, 400, dtype=np.int64).astype(np.uint64)
    for s0, ss, d0, ds in ((0, 8, 0, 8), (3, 32, 5, 8), (1, 9, 16, 40), (7, 8, 1, 11)):
        dst = np.zeros(400, np.uint64)
        _transpose(src, s0, ss, dst, d0, ds)
        block = np.array([src[s0 + i * ss:s0 + i * ss + 8] for i in range(8)])  # row i: src[s0 + i ss + j]
        got = np.array([dst[d0 + j * ds:d0 + j * ds + 8] for j in range(8)])  # row j: dst[d0 + j ds + i]
        assert np.array_equal(got, block.T), (s0, ss, d0, ds)
        touched = np.zeros(400, bool)
        for j in range(8):
            touched[d0 + j * ds:d0 + j * ds + 8] = True
        assert (dst[~touched] == 0).all()
