"""Bit-packed storage of Life (64 cells per uint64 word) and the rule masks of the numba
kernels (reference.automata.kernels, imported on first use so that loading the method does
not load numba)."""
from __future__ import annotations

import numpy as np

_K = {}
BLOCK = 128  # rows a block of the B3/S23 kernel: its hsum scratch, 2 x 130 rows, stays in L2


def scratch(nw, block=BLOCK):
    """The B3/S23 kernel's hsum scratch: two ((block + 2) nw,) uint64 views of one buffer, the
    second 40 words (320 bytes) past the end of the first so that the two streams (and the
    rows of the lattice, 512-byte multiples apart) do not share their low 12 address bits (a
    load that looks like it aliases a recent store 4 KiB away waits for it; two separate
    allocations measured 5.8e10 against 6.2e10 cell updates/s with 128-row blocks, one run)."""
    m = (block + 2) * nw
    buf = np.empty(2 * m + 40, np.uint64)
    return buf[:m], buf[m + 40:]


def kernels():
    """The compiled sweep (numba, cached on disk): band, one generation of a range of rows
    without the GIL; and numba itself."""
    if not _K:
        import numba

        from . import kernels as k
        _K.update(band=k.band, nb=numba)
    return _K


def run_serial(a, b, n, born, keep, special, block=BLOCK):
    """n generations on one thread: one compiled call a generation (a few microseconds of
    Python against the generation's 0.1-1 ms). Returns (current, spare)."""
    band = kernels()["band"]
    buf = np.empty((3, 2, a.shape[1]), np.uint64)
    h0, h1 = scratch(a.shape[1], block)
    for _ in range(n):
        band(a, b, 0, a.shape[0], born, keep, special, buf, h0, h1)
        a, b = b, a
    return a, b


def run_threaded(a, b, n, born, keep, special, threads, block=BLOCK):
    """n generations with `threads` Python threads, each running the compiled `band` on its
    share of the rows (numba releases the GIL), a barrier after every generation so that no
    row is read before the generation that writes it is complete. Returns (current, spare)."""
    import threading
    from concurrent.futures import ThreadPoolExecutor

    band = kernels()["band"]
    ny, nw = a.shape
    edges = np.linspace(0, ny, threads + 1).astype(int)
    barrier = threading.Barrier(threads)

    def work(k):
        buf = np.empty((3, 2, nw), np.uint64)
        h0, h1 = scratch(nw, block)
        src, dst = a, b
        for _ in range(n):
            band(src, dst, edges[k], edges[k + 1], born, keep, special, buf, h0, h1)
            barrier.wait()
            src, dst = dst, src

    with ThreadPoolExecutor(threads) as ex:
        list(ex.map(work, range(threads)))
    return (a, b) if n % 2 == 0 else (b, a)


def rule_masks(births, survivals):
    """(born, keep, special): (10,) uint64 masks over the 9-sum s (all ones where a dead cell
    with s live cells around it is born / a live cell with 9-sum s survives, i.e. s - 1 in
    survivals) and whether the rule is B3/S23 (the specialised formula)."""
    ones = np.uint64(0xFFFFFFFFFFFFFFFF)
    born = np.array([ones if s in births else 0 for s in range(10)], np.uint64)
    keep = np.array([ones if s >= 1 and s - 1 in survivals else 0 for s in range(10)], np.uint64)
    return born, keep, (set(births), set(survivals)) == ({3}, {2, 3})


def pack(cells: np.ndarray) -> np.ndarray:
    """(ny, nx) 0/1 -> (ny, nx // 64) uint64, bit b of word w = column 64 w + b."""
    ny, nx = cells.shape
    by = np.packbits(cells.astype(np.uint8), axis=1, bitorder="little")
    return np.ascontiguousarray(by).view("<u8").reshape(ny, nx // 64).astype(np.uint64)


def unpack(words: np.ndarray) -> np.ndarray:
    """(ny, nw) uint64 -> (ny, 64 nw) uint8."""
    ny, nw = words.shape
    by = np.ascontiguousarray(words.astype("<u8")).view(np.uint8).reshape(ny, nw * 8)
    return np.unpackbits(by, axis=1, bitorder="little")


def popcount(words: np.ndarray) -> int:
    """Number of live cells."""
    return int(np.unpackbits(np.ascontiguousarray(words).view(np.uint8)).sum())
