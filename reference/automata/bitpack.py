"""Bit-packed storage of Life (64 cells per uint64 word) and the rule masks of the numba
kernels (partival.reference.automata.kernels, imported on first use so that loading the method does
not load numba).

Layout (chapter 10.3; the kernels' docstring says why): words (ny, nw + 2), nw = nx / 64,
column-strided -- bit b of word 1 + k is column b nw + k -- with a ghost word at each end of a
row: word 0 = word nw rotated left one bit, word nw + 1 = word 1 rotated right one bit."""
from __future__ import annotations

import numpy as np

_K = {}


def kernels():
    """The compiled sweep (numba, cached on disk): band, one generation of a range of rows
    without the GIL; and numba itself."""
    if not _K:
        import numba

        from . import kernels as k
        _K.update(band=k.band, generations=k.generations, tiles_pass=k.tiles_pass,
                  generations_shared=k.generations_shared, nb=numba)
    return _K


# temporal blocking (kernels.tiles_pass) beyond this lattice size (both buffers): below it the
# lattice sits in the caches, where a generation a sweep is as fast and recomputes no halo (the
# plain sweep's prefetch starts at the same size, kernels.PREFETCH_ABOVE: this machine's L3)
BLOCK_ABOVE = 32 * 2 ** 20
BLOCKING = (112, 16)  # (rows of a tile's band, generations a pass): 0.6 MiB of tile at 16384 columns


def _blocking(a, b, blocking):
    if blocking == "auto":
        return BLOCKING if a.nbytes + b.nbytes > BLOCK_ABOVE else None
    return blocking


def tile_shape(nw, band_rows, depth, special=False) -> tuple:
    """The words of one tile buffer: (band_rows + 2 depth, nw + 2), or for B3/S23 where nw % 64 ==
    0 (nx a multiple of 4096) the vector-strided rows of kernels.tile_life, (band_rows + 2 depth,
    nw + 16)."""
    return (band_rows + 2 * depth, nw + 16 if special and nw % 64 == 0 else nw + 2)


def tiles_nbytes(nw, band_rows, depth, special=False, threads=1) -> int:
    """Bytes of the tiles of `threads` threads: two tile buffers (tile_shape) each."""
    rows, words = tile_shape(nw, band_rows, depth, special)
    return 2 * threads * 8 * rows * words


def _tiles(a, band_rows, depth, special=False):
    """The two buffers of a thread's tiles (tile_shape); vector-strided ones 64-byte aligned (its
    loads are whole cache lines)."""
    nw = a.shape[1] - 2
    shape = tile_shape(nw, band_rows, depth, special)
    if shape[1] == a.shape[1]:
        return np.empty(shape, np.uint64), np.empty(shape, np.uint64)
    out = []
    for _ in range(2):
        buf = np.empty(shape[0] * shape[1] + 8, np.uint64)
        off = (-buf.ctypes.data % 64) // 8
        out.append(buf[off:off + shape[0] * shape[1]].reshape(shape))
    return tuple(out)


def _chunk(a) -> int:
    """Generations a compiled call: about 2^27 word updates (a small lattice's generation costs
    about a Python call; an interrupt is seen between calls)."""
    return max(1, 2 ** 27 // a.size)


def run_serial(a, b, n, born, keep, special, blocking="auto"):
    """n generations on one thread, in compiled calls of about 2^27 word updates each
    (kernels.generations: a small lattice's generation costs about a Python call; an interrupt
    is seen between calls), or by temporal blocking (blocking: (band rows, generations a pass),
    "auto": BLOCKING beyond BLOCK_ABOVE bytes; the same states). a, b (ny, nw + 2) words.
    Returns (current, spare)."""
    buf = np.empty((3, 2, a.shape[1]), np.uint64)
    blocking = _blocking(a, b, blocking)
    if blocking:
        band_rows, depth = blocking
        x, y = _tiles(a, band_rows, depth, special)
        for k in range(0, n, depth):
            kernels()["tiles_pass"](a, b, min(depth, n - k), 0, a.shape[0], band_rows, born, keep, special,
                                    buf, x, y)
            a, b = b, a
        return a, b
    chunk = _chunk(a)
    for k in range(0, n, chunk):
        a, b = kernels()["generations"](a, b, min(chunk, n - k), born, keep, special, buf)
    return a, b


def run_threaded(a, b, n, born, keep, special, threads, blocking="auto"):
    """n generations with `threads` Python threads, each running the compiled generations of
    its share of the rows (numba releases the GIL) with a barrier after every generation inside
    the compiled loop (kernels.generations_shared: flags, spinning then yielding), so that no
    row is read before the generation that writes it is complete; by temporal blocking, a
    Python barrier after each pass. Returns (current, spare)."""
    import threading
    from concurrent.futures import ThreadPoolExecutor

    shared, tiles_pass = kernels()["generations_shared"], kernels()["tiles_pass"]
    ny, w = a.shape
    edges = np.linspace(0, ny, threads + 1).astype(int)
    blocking = _blocking(a, b, blocking)
    barrier = threading.Barrier(threads) if blocking else None  # the passes' barrier
    flags = np.zeros(threads, np.uint64)  # the generation each thread has finished
    chunk = _chunk(a)

    def work(k):
        buf = np.empty((3, 2, w), np.uint64)
        src, dst = a, b
        if blocking:  # a pass of up to depth generations over the thread's tiles, then the barrier
            band_rows, depth = blocking
            x, y = _tiles(a, band_rows, depth, special)
            for g in range(0, n, depth):
                tiles_pass(src, dst, min(depth, n - g), edges[k], edges[k + 1], band_rows, born, keep,
                           special, buf, x, y)
                barrier.wait()
                src, dst = dst, src
            return
        for g0 in range(0, n, chunk):  # the barrier of every generation inside the compiled loop
            src, dst = shared(src, dst, g0, min(chunk, n - g0), edges[k], edges[k + 1], born, keep,
                              special, buf, flags, k)

    with ThreadPoolExecutor(threads) as ex:
        list(ex.map(work, range(threads)))
    passes = -(-n // blocking[1]) if blocking else n
    return (a, b) if passes % 2 == 0 else (b, a)


def rule_masks(births, survivals):
    """(born, keep, special): (10,) uint64 masks over the 9-sum s (all ones where a dead cell
    with s live cells around it is born / a live cell with 9-sum s survives, i.e. s - 1 in
    survivals) and whether the rule is B3/S23 (the specialised formula)."""
    ones = np.uint64(0xFFFFFFFFFFFFFFFF)
    born = np.array([ones if s in births else 0 for s in range(10)], np.uint64)
    keep = np.array([ones if s >= 1 and s - 1 in survivals else 0 for s in range(10)], np.uint64)
    return born, keep, (set(births), set(survivals)) == ({3}, {2, 3})


def spare(words: np.ndarray) -> np.ndarray:
    """An uninitialised array like `words` (the other buffer of the generation swap) starting
    32 bytes below it modulo 4 KiB. Two plain allocations of a 4096^2 lattice land 16 bytes
    apart modulo 4 KiB, where a load and an older store of the same word index look alike to
    the CPU's 4 KiB-aliasing check. Placed -32 bytes apart the B3/S23 kernel ran faster in four
    of five interleaved runs (median 6.0-7.7e10 against 5.4-6.8e10 cell updates/s, 4096^2, load
    2-2.4; the fifth 5.9e10 against 6.9e10); the old shifted-word kernel gained nothing."""
    n = words.size
    buf = np.empty(n + 512, np.uint64)
    off = ((words.ctypes.data - 32 - buf.ctypes.data) % 4096) // 8
    return buf[off:off + n].reshape(words.shape)


def pack(cells: np.ndarray) -> np.ndarray:
    """(ny, nx) 0/1, nx a multiple of 64 -> (ny, nx / 64 + 2) uint64: bit b of word 1 + k =
    column b nw + k, and the two ghost words."""
    ny, nx = cells.shape
    nw = nx // 64
    by = np.packbits(np.asarray(cells, np.uint8).reshape(ny, 64, nw).transpose(0, 2, 1), axis=2,
                     bitorder="little")  # (ny, nw, 8): word k's bits b = columns b nw + k
    words = np.empty((ny, nw + 2), np.uint64)
    words[:, 1:nw + 1] = np.ascontiguousarray(by).view("<u8").reshape(ny, nw)
    one, s63 = np.uint64(1), np.uint64(63)
    words[:, 0] = (words[:, nw] << one) | (words[:, nw] >> s63)
    words[:, nw + 1] = (words[:, 1] >> one) | (words[:, 1] << s63)
    return words


def unpack(words: np.ndarray) -> np.ndarray:
    """(ny, nw + 2) uint64 -> (ny, 64 nw) uint8 (the ghosts dropped)."""
    ny, nw = words.shape[0], words.shape[1] - 2
    by = np.ascontiguousarray(words[:, 1:nw + 1].astype("<u8")).view(np.uint8).reshape(ny, nw, 8)
    bits = np.unpackbits(by, axis=2, bitorder="little")  # (ny, nw, 64): [j, k, b]
    return np.ascontiguousarray(bits.transpose(0, 2, 1)).reshape(ny, 64 * nw)


def popcount(words: np.ndarray) -> int:
    """Number of live cells (the ghosts, copies, not counted)."""
    return int(np.unpackbits(np.ascontiguousarray(words[:, 1:-1]).view(np.uint8)).sum())
