"""Bit-sliced fast path of the lattice gas (chapter 10.3.3: "memory cycling through a look-up
table" replaced by boolean algebra on 64 sites at once).

State: planes (nbits, ny, nw) uint64, bit b of word w of row j = link k of site i = 64 w + b,
kept in a stored layout (below: blocks of rows of one parity, ghost rows and ghost words) so
that one vectorised loop runs over many rows at once. A sweep pulls every link from its
upstream neighbour (shifting words by one bit across word boundaries; on the triangular lattice
the column step depends on the source row's parity) and applies the collision of
partival.reference.lattice_gas.rules written as boolean algebra:

  HPP:   pair = n0 n2 ~n1 ~n3 | n1 n3 ~n0 ~n2;  n_k ^= pair.
  FHP-I: D_a = n_a n_a+3 ~(o_a+1 | o_a+2), o_a = n_a | n_a+3 (head-on pair on axis a),
         T = (n0^n3)(n1^n4)(n2^n5) ~((n0^n2) | (n2^n4)) (one particle per axis, alternating:
         the triples {0, 2, 4} and {1, 3, 5}),
         n_k ^= T | D_a | r D_a-1 | ~r D_a+1   (a = k mod 3; r: chirality bit).
Then bounce-back on solid sites, bulk forcing (3 -> 0) and the moving-wall drive (2 -> 1,
4 -> 5) with Bernoulli bits from the same counter-based hash as the look-up-table engine, so
the two give identical states (asserted in tests/test_lattice_gas_fast.py).
FHP-II adds the rest plane n6: X_i = n6 [moving = {i}] | ~n6 [moving = {i-1, i+1}] flips links
i-1, i, i+1 and the rest bit (rest + single <-> pair at +-60 degrees).

Memory traffic per site update: nbits bits read + nbits written (FHP-I 1.5 bytes, HPP 1 byte).
numba is imported on first use only.
"""
from __future__ import annotations

import numpy as np

from .rules import unpack_bits

_K = {}


def kernels():
    """The numba sweeps (compiled on first use, cached on disk)."""
    if not _K:
        import numba

        from . import kernels as k
        _K.update(tri=k.advance_tri, sq=k.advance_sq, tri_par=k.advance_tri_par, sq_par=k.advance_sq_par,
                  blocked=k.advance_blocked, blocked_par=k.advance_blocked_par, copy=k.copy_kernel, nb=numba)
    return _K


def pack(cells: np.ndarray, nbits: int) -> np.ndarray:
    """(ny, nx) uint8 states -> (nbits, ny, nx // 64) uint64 planes (bit i mod 64 of word
    i // 64 = link k of site i), one plane at a time into one scratch byte a site (packbits
    packs any nonzero byte as a 1; fresh temporaries of a shift and a mask per plane cost more in
    first-touch page faults than the packing: 1.7 s for one plane of 16384^2 sites)."""
    ny, nx = cells.shape
    out = np.empty((nbits, ny, nx // 64), np.uint64)
    scratch = np.empty_like(cells, np.uint8)
    for k in range(nbits):
        np.bitwise_and(cells, np.uint8(1 << k), out=scratch)
        out[k] = np.packbits(scratch, axis=-1, bitorder="little").view("<u8")
    return out


def unpack(planes: np.ndarray) -> np.ndarray:
    """(nbits, ny, nw) uint64 planes -> (ny, 64 nw) uint8 states."""
    nbits, ny, nw = planes.shape
    out = np.zeros((ny, 64 * nw), np.uint8)
    for k in range(nbits):
        out |= unpack_bits(planes[k], 64 * nw) << np.uint8(k)
    return out


def pack_mask(mask: np.ndarray) -> np.ndarray:
    """(ny, nx) bool -> (ny, nx // 64) uint64, as pack's one plane (packbits takes the booleans
    themselves: no uint8 copy)."""
    return np.packbits(np.asarray(mask, bool), axis=-1, bitorder="little").view("<u8")


# --- storage: blocks of rows, ghost rows and ghost words ----------------------------------------
# The sweep runs one long vectorised loop over many rows at once, which needs every row of the
# loop to pull with the same offsets and shifts. On the triangular lattice the column step
# depends on the source row's parity, so the rows are stored in nblk = 2 blocks (even rows,
# then odd rows; HPP: nblk = 1), each block between two ghost rows (the periodic wrap in y), and
# every row between two ghost words (the wrap in x): a plane is (ny + 2 nblk, nw + 2) words.
# Row j = nblk i + b is stored at row b (H + 2) + 1 + i, H = ny / nblk.

def nblocks(lattice) -> int:
    return 2 if lattice.name == "triangular" else 1


def stored_row(j, ny: int, nblk: int):
    """Stored row of lattice row j (int or array)."""
    h = ny // nblk
    return (j % nblk) * (h + 2) + 1 + j // nblk


def word_counters(ny: int, nw: int, nblk: int) -> np.ndarray:
    """(ny, nw) uint64 counter of each word for the random streams: its position in a stored
    plane, so that the flat loop's counter is its loop index (the look-up-table engine draws
    its random words from the same counters)."""
    s = stored_row(np.arange(ny), ny, nblk)
    return (s[:, None] * (nw + 2) + 1 + np.arange(nw)[None, :]).astype(np.uint64)


def to_storage(planes: np.ndarray, nblk: int) -> np.ndarray:
    """(nbits, ny, nw) planes -> (nbits, ny + 2 nblk, nw + 2) stored planes, ghosts filled."""
    nbits, ny, nw = planes.shape
    h = ny // nblk
    out = np.zeros((nbits, ny + 2 * nblk, nw + 2), np.uint64)
    for b in range(nblk):
        rows = planes[:, b::nblk]
        r0 = b * (h + 2)
        out[:, r0 + 1:r0 + h + 1, 1:nw + 1] = rows
        out[:, r0, 1:nw + 1], out[:, r0 + h + 1, 1:nw + 1] = rows[:, -1], rows[:, 0]
    out[:, :, 0], out[:, :, nw + 1] = out[:, :, nw], out[:, :, 1]
    return out


def from_storage(stored: np.ndarray, nblk: int) -> np.ndarray:
    """Inverse of to_storage."""
    nbits, ns, w2 = stored.shape
    ny = ns - 2 * nblk
    return stored[:, stored_row(np.arange(ny), ny, nblk), 1:w2 - 1]


def pull_layout(lattice, ny: int):
    """(offs, dxs), each (nblk, nlinks) int64: the stored-row offset of link k's source row from
    a destination row of block b, and the column shift of that pull (the source row's parity)."""
    nblk = nblocks(lattice)
    h = ny // nblk
    offs = np.zeros((nblk, lattice.nbits), np.int64)
    dxs = np.zeros((nblk, lattice.nbits), np.int64)
    for b in range(nblk):
        for k in range(lattice.moving):
            dy = int(lattice.dy[k])
            bq = (b - dy) % nblk  # block of the source row
            offs[b, k] = bq * (h + 2) + (b - dy - bq) // nblk - b * (h + 2)
            dxs[b, k] = lattice.dx[bq if nblk == 2 else 0, k]
    return offs, dxs


def work_list(special: np.ndarray, nblk: int, nw: int, chunk_words: int = 2048) -> np.ndarray:
    """(n, 7) int64 work items (kind, block, first stored row, end, first lattice row, counter
    offset 0, counted 1; the last two for the tiles of temporal blocking, kernels.tile): runs of
    rows of one block, kind 0 without a special row (the flat vectorised loop), kind 1 with only
    special ones (solid or driving sites: the word loop), cut to about chunk_words words each so
    that threads share the work; in lattice order. special: (ny,) bool."""
    ny = special.shape[0]
    h = ny // nblk
    rows = max(1, chunk_words // (nw + 2))
    items = []
    for b in range(nblk):
        sp = np.asarray(special[b::nblk], bool)
        i = 0
        while i < h:
            e = i + 1
            while e < h and sp[e] == sp[i] and e - i < rows:
                e += 1
            s0 = b * (h + 2) + 1
            items.append((int(sp[i]), b, s0 + i, s0 + e, nblk * i + b, 0, 1))
            i = e
    # in lattice order, both blocks interleaved: the threads' static shares are then bands of
    # the lattice, and a thread's pulls from the other block mostly read rows it wrote itself
    items.sort(key=lambda it: (it[4], it[1]))
    return np.array(items, np.int64)
