"""Bit-packed Life (64 cells per uint64 word), numba: the fast path of the Moore rules,
tested equal to the look-up-table engine (reference.automata.lut) cell for cell.

Storage: words (ny, nw) uint64, bit b of word w = cell (j, 64 w + b); periodic in both
directions (the plane is the torus with an empty border, reference.automata.plane).

One generation, for each row: the horizontal sum of each cell and its two neighbours is a
2-bit number (s0, s1) per cell, made with one full adder on the shifted words (neighbour
i - 1: x << 1 carrying bit 63 of the word to the left; i + 1: x >> 1 carrying bit 0 of the
word to the right). The 3 x 3 sum (the cell itself plus its 8 neighbours, 0-9) is the sum of
three rows' 2-bit numbers, 4 bits (x0, h0, h1, h2) per cell, built with carry-save adders:
64 cells per instruction, and four words per AVX2 instruction where the compiler vectorises
the loop over a row's words. Threads (bitpack.run_threaded) run `band` on bands of rows
without the GIL, a barrier between generations: no second, parallel compile. The rule acts on the 9-sum s = n + alive: a dead cell is born
when s in B, a live one survives when s - 1 in S. For B3/S23 that is
  new = (s == 3) | (alive & s == 4)
(the classic form of the rule on the 9-sum); any other outer-totalistic rule is evaluated as
a multiplexer tree on the four sum bits with the two rule masks (slower, same result).
Each row's horizontal sums are computed once and used by the three rows that need them.
"""
from __future__ import annotations

import numba as nb
import numpy as np

ONE, S63 = np.uint64(1), np.uint64(63)


@nb.njit(cache=True, inline="always")
def hsum(row, s0, s1):
    """(s0, s1)[w]: bits of the sum of cells i - 1, i, i + 1 of one row (periodic). The
    interior loop has no branch so that it vectorises; the two end words wrap."""
    nw = row.shape[0]
    for w in range(1, nw - 1):
        x = row[w]
        left = (x << ONE) | (row[w - 1] >> S63)
        right = (x >> ONE) | (row[w + 1] << S63)
        t = left ^ x
        s0[w] = t ^ right
        s1[w] = (left & x) | (right & t)
    for w in (0, nw - 1):
        x = row[w]
        left = (x << ONE) | (row[(w - 1) % nw] >> S63)
        right = (x >> ONE) | (row[(w + 1) % nw] << S63)
        t = left ^ x
        s0[w] = t ^ right
        s1[w] = (left & x) | (right & t)


@nb.njit(cache=True, inline="always")
def mux(c, a, b):
    """c ? a : b, bitwise."""
    return b ^ (c & (a ^ b))


@nb.njit(cache=True, inline="always")
def nine_sum(a0, a1, b0, b1, c0, c1):
    """4 bits (x0, h0, h1, h2) of the sum of three 2-bit numbers (carry-save adders)."""
    t = a0 ^ b0
    x0 = t ^ c0
    k0 = (a0 & b0) | (c0 & t)
    t = a1 ^ b1
    y0 = t ^ c1
    y1 = (a1 & b1) | (c1 & t)
    h0 = y0 ^ k0
    cr = y0 & k0
    return x0, h0, y1 ^ cr, y1 & cr


@nb.njit(cache=True, inline="always")
def rule_of(x0, h0, h1, h2, m):
    """m[s] for the 9-sum s = x0 + 2 h0 + 4 h1 + 8 h2, bitwise; m: (10,) uint64, 0 or ~0."""
    lo = mux(h1, mux(h0, mux(x0, m[7], m[6]), mux(x0, m[5], m[4])),
             mux(h0, mux(x0, m[3], m[2]), mux(x0, m[1], m[0])))
    return mux(h2, mux(x0, m[9], m[8]), lo)


@nb.njit(cache=True, inline="always")
def row_life(a0, a1, b0, b1, c0, c1, mid, out):
    """B3/S23 on the 9-sum s (bits x0, h0, h1, h2): (s == 3) | (alive & (s == 4))."""
    for w in range(mid.shape[0]):
        p, q, r = a0[w], b0[w], c0[w]
        t = p ^ q
        x0 = t ^ r
        k0 = (p & q) | (r & t)
        p, q, r = a1[w], b1[w], c1[w]
        t = p ^ q
        y0 = t ^ r
        y1 = (p & q) | (r & t)
        h0 = y0 ^ k0
        cr = y0 & k0
        h1 = y1 ^ cr
        h2 = y1 & cr
        alive = mid[w]
        out[w] = ~h2 & ((x0 & h0 & ~h1) | (alive & ~(x0 | h0) & h1))


@nb.njit(cache=True, inline="always")
def row_rule(a0, a1, b0, b1, c0, c1, mid, out, born, keep):
    """Any outer-totalistic rule: alive ? keep[s] : born[s]."""
    for w in range(mid.shape[0]):
        x0, h0, h1, h2 = nine_sum(a0[w], a1[w], b0[w], b1[w], c0[w], c1[w])
        out[w] = mux(mid[w], rule_of(x0, h0, h1, h2, keep), rule_of(x0, h0, h1, h2, born))


@nb.njit(cache=True)
def band_life(src, dst, j0, j1, buf):
    """Rows j0 <= j < j1 of dst = one B3/S23 generation of src; buf (3, 2, nw) scratch: the
    horizontal sums of the rows above, at and below the current one, in rotation."""
    ny = src.shape[0]
    hsum(src[(j0 - 1) % ny], buf[0, 0], buf[0, 1])
    hsum(src[j0], buf[1, 0], buf[1, 1])
    for j in range(j0, j1):
        k = j - j0
        ia, ib, ic = k % 3, (k + 1) % 3, (k + 2) % 3
        hsum(src[j + 1 if j + 1 < ny else 0], buf[ic, 0], buf[ic, 1])
        row_life(buf[ia, 0], buf[ia, 1], buf[ib, 0], buf[ib, 1], buf[ic, 0], buf[ic, 1], src[j], dst[j])


@nb.njit(cache=True)
def band_rule(src, dst, j0, j1, buf, born, keep):
    """The same for any outer-totalistic rule (masks born, keep over the 9-sum)."""
    ny = src.shape[0]
    hsum(src[(j0 - 1) % ny], buf[0, 0], buf[0, 1])
    hsum(src[j0], buf[1, 0], buf[1, 1])
    for j in range(j0, j1):
        k = j - j0
        ia, ib, ic = k % 3, (k + 1) % 3, (k + 2) % 3
        hsum(src[j + 1 if j + 1 < ny else 0], buf[ic, 0], buf[ic, 1])
        row_rule(buf[ia, 0], buf[ia, 1], buf[ib, 0], buf[ib, 1], buf[ic, 0], buf[ic, 1], src[j], dst[j],
                 born, keep)


@nb.njit(cache=True, nogil=True)
def band(src, dst, j0, j1, born, keep, special, buf):
    """Rows j0 <= j < j1 of dst = one generation of src (the rule's branch taken once a band)."""
    if special:
        band_life(src, dst, j0, j1, buf)
    else:
        band_rule(src, dst, j0, j1, buf, born, keep)
