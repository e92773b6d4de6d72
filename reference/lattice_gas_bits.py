"""Bit-sliced fast path of the lattice gas (chapter 10.3.3: "memory cycling through a look-up
table" replaced by boolean algebra on 64 sites at once).

State: planes (nbits, ny, nw) uint64, bit b of word w of row j = link k of site i = 64 w + b.
A sweep pulls every link from its upstream neighbour (shifting words by one bit across word
boundaries; on the triangular lattice the column step depends on the source row's parity)
and applies the collision of reference.lattice_gas_rules written as boolean algebra:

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

_K = {}


def kernels():
    """The numba sweeps (compiled on first use, cached on disk)."""
    if not _K:
        import numba

        from .lattice_gas_numba import kernels as k
        _K.update(tri=k.advance_tri, sq=k.advance_sq, tri_par=k.advance_tri_par, sq_par=k.advance_sq_par,
                  copy=k.copy_kernel, nb=numba)
    return _K


def pack(cells: np.ndarray, nbits: int) -> np.ndarray:
    """(ny, nx) uint8 states -> (nbits, ny, nx // 64) uint64 planes."""
    ny, nx = cells.shape
    bits = ((cells[None] >> np.arange(nbits, dtype=np.uint8)[:, None, None]) & 1).astype(np.uint64)
    bits = bits.reshape(nbits, ny, nx // 64, 64) << np.arange(64, dtype=np.uint64)
    return np.bitwise_or.reduce(bits, axis=-1)


def unpack(planes: np.ndarray) -> np.ndarray:
    """(nbits, ny, nw) uint64 planes -> (ny, 64 nw) uint8 states."""
    nbits, ny, nw = planes.shape
    b = (planes[..., None] >> np.arange(64, dtype=np.uint64)) & np.uint64(1)
    b = b.reshape(nbits, ny, nw * 64).astype(np.uint8)
    return np.bitwise_or.reduce(b << np.arange(nbits, dtype=np.uint8)[:, None, None], axis=0)


def pack_mask(mask: np.ndarray) -> np.ndarray:
    """(ny, nx) bool -> (ny, nx // 64) uint64."""
    return pack(mask.astype(np.uint8), 1)[0]
