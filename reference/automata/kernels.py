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
without the GIL, a barrier between generations: no second, parallel compile.

The rule acts on the 9-sum s = n + alive: a dead cell is born when s in B, a live one
survives when s - 1 in S. B3/S23 (band_life) runs in blocks of rows: the hsums of a block's
rows by one flat loop over all their words (row ends fixed after), then the block's output
rows by a second flat loop that needs s only mod 8,
  new = (s == 3) | (alive & s == 4) = (s0 == s1) & (s1 != s2) & (s0 | alive),
about 29 operations a word in all (11 hsum + 18). Any other outer-totalistic rule
(band_rule) is evaluated row by row as a multiplexer tree on the four sum bits with the two
rule masks (slower, same result); each row's horizontal sums are computed once and used by
the three rows that need them.
"""
from __future__ import annotations

import numba as nb
import numpy as np

ONE, S63 = np.uint64(1), np.uint64(63)
FAST = dict(fastmath=True, boundscheck=False, error_model="numpy")


@nb.njit(cache=True, inline="always", **FAST)
def add3(before, x, after):
    """(s0, s1): bits of the sum of cells i - 1, i, i + 1 of word x, bit 63 of the word before
    and bit 0 of the word after carried in."""
    left = (x << ONE) | (before >> S63)
    right = (x >> ONE) | (after << S63)
    t = left ^ x
    return t ^ right, (left & x) | (right & t)


@nb.njit(cache=True, inline="always")
def hsum(row, s0, s1):
    """(s0, s1)[w]: bits of the sum of cells i - 1, i, i + 1 of one row (periodic). The
    interior loop has no branch so that it vectorises; the two end words wrap."""
    nw = row.shape[0]
    for w in range(1, nw - 1):
        s0[w], s1[w] = add3(row[w - 1], row[w], row[w + 1])
    for w in (0, nw - 1):
        s0[w], s1[w] = add3(row[(w - 1) % nw], row[w], row[(w + 1) % nw])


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
def row_rule(a0, a1, b0, b1, c0, c1, mid, out, born, keep):
    """Any outer-totalistic rule: alive ? keep[s] : born[s]."""
    for w in range(mid.shape[0]):
        x0, h0, h1, h2 = nine_sum(a0[w], a1[w], b0[w], b1[w], c0[w], c1[w])
        out[w] = mux(mid[w], rule_of(x0, h0, h1, h2, keep), rule_of(x0, h0, h1, h2, born))


@nb.njit(cache=True, **FAST)
def hsum_rows(x, h0, h1, nw):
    """hsum of whole rows stored flat: x (m,) = m // nw rows of nw words; h0, h1 (m,) out.
    One long branch-free loop over the flat words (vectorised, without the start-up and scalar
    tail of a loop per 64-word row), taking the word before and after in flat order, then the
    first and last word of each row redone with the row's own wrap-around (unsigned indices:
    no negative-index test)."""
    m = x.shape[0]
    xl, xc, xr = x[0:m - 2], x[1:m - 1], x[2:m]
    o0, o1 = h0[1:m - 1], h1[1:m - 1]
    for k in range(m - 2):
        o0[k], o1[k] = add3(xl[k], xc[k], xr[k])
    NW = np.uint64(nw)
    for row in range(m // nw):
        s = np.uint64(row) * NW
        e = s + NW - ONE
        if nw == 1:
            h0[s], h1[s] = add3(x[s], x[s], x[s])
        else:
            h0[s], h1[s] = add3(x[e], x[s], x[s + ONE])
            h0[e], h1[e] = add3(x[e - ONE], x[e], x[s])


@nb.njit(cache=True, **FAST)
def life_rows(H0, H1, mid, out, nw):
    """B3/S23 for the rows of mid (flat, m words) from the hsums H0, H1 of the rows above, at
    and below each of them (flat, m + 2 nw words, one row before and after). The 9-sum s = a +
    b + c of the three rows' 2-bit sums is needed only mod 8 (s <= 9, so s mod 8 in {3, 4}
    means s in {3, 4}), and next = (s == 3) | (alive & s == 4) is (bits s2 s1 s0)
    s0 == s1, s1 != s2 (s is 3 or 4) and (s0 | alive) (3, or 4 on a live cell): 18 operations
    a word instead of the 22 of the full 4-bit sum and rule."""
    m = out.shape[0]
    a0, b0, c0 = H0[0:m], H0[nw:nw + m], H0[2 * nw:2 * nw + m]
    a1, b1, c1 = H1[0:m], H1[nw:nw + m], H1[2 * nw:2 * nw + m]
    for k in range(m):
        p, q, r = a0[k], b0[k], c0[k]
        t = p ^ q
        s0 = t ^ r
        k0 = (p & q) | (r & t)
        p, q, r = a1[k], b1[k], c1[k]
        u = p ^ q
        y = u ^ r
        yc = (p & q) | (r & u)
        s1 = y ^ k0
        s2 = yc ^ (y & k0)
        out[k] = ~(s0 ^ s1) & (s1 ^ s2) & (s0 | mid[k])


@nb.njit(cache=True, **FAST)
def band_life(src, dst, j0, j1, H0, H1):
    """Rows j0 <= j < j1 of dst = one B3/S23 generation of src, in blocks of B rows: the
    hsums of rows r0 - 1 .. r1 of a block (H0, H1: ((B + 2) nw,) scratch, slot i = row r0 - 1
    + i) by one flat pass, then the block's B output rows by one flat pass; the last two
    slots become the first two of the next block."""
    ny, nw = src.shape
    nb_ = H0.shape[0] // nw - 2
    fs, fd = src.reshape(ny * nw), dst.reshape(ny * nw)
    hsum_rows(src[(j0 - 1) % ny], H0[0:nw], H1[0:nw], nw)
    hsum_rows(src[j0], H0[nw:2 * nw], H1[nw:2 * nw], nw)
    r0 = j0
    while r0 < j1:
        r1 = min(r0 + nb_, j1)
        n = r1 - r0
        if n > 1:  # rows r0 + 1 .. r1 - 1 are contiguous; row r1 may wrap to 0
            hsum_rows(fs[(r0 + 1) * nw:r1 * nw], H0[2 * nw:(n + 1) * nw], H1[2 * nw:(n + 1) * nw], nw)
        last = r1 if r1 < ny else 0
        hsum_rows(src[last], H0[(n + 1) * nw:(n + 2) * nw], H1[(n + 1) * nw:(n + 2) * nw], nw)
        life_rows(H0[0:(n + 2) * nw], H1[0:(n + 2) * nw], fs[r0 * nw:r1 * nw], fd[r0 * nw:r1 * nw], nw)
        H0[0:2 * nw] = H0[n * nw:(n + 2) * nw]
        H1[0:2 * nw] = H1[n * nw:(n + 2) * nw]
        r0 = r1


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
def band(src, dst, j0, j1, born, keep, special, buf, H0, H1):
    """Rows j0 <= j < j1 of dst = one generation of src (the rule's branch taken once a band);
    buf (3, 2, nw) scratch of the general rule, H0, H1 ((B + 2) nw,) of B3/S23."""
    if special:
        band_life(src, dst, j0, j1, H0, H1)
    else:
        band_rule(src, dst, j0, j1, buf, born, keep)
