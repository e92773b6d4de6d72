"""Bit-packed Life (64 cells per uint64 word), numba: the fast path of the Moore rules of
chapter 10.3 (a cellular automaton as "an extreme form of a SIMD parallel computer", 10.3.3),
tested equal to the look-up-table engine (partival.reference.automata.lut) cell for cell.

Storage (partival.reference.automata.bitpack): words (ny, nw + 2) uint64, nw = nx / 64, column-strided:
bit b of word 1 + k holds cell (j, b nw + k), 0 <= k < nw. So the left and right neighbours of
every cell of word 1 + k are the SAME bit of words k and 2 + k, no shift needed, except at the
row's ends, kept as two ghost words: word 0 = word nw rotated left by one bit (the left
neighbour of column b nw is column b nw - 1 = bit b - 1 of word nw; of column 0 the last
column, bit 63 of word nw), word nw + 1 = word 1 rotated right by one bit (the right neighbour of
column b nw + nw - 1 is bit b + 1 of word 1; of the last column bit 0). Each output row
writes its ghosts, so the next generation reads them. One-word rows (nx = 64) are the same
rule: both ghosts are the word itself, rotated. Periodic in both directions (the plane is
the torus with an empty border, partival.reference.automata.plane).

One generation of Life (B3/S23): per row t = l ^ r, c = l & r (the two-cell sum l + r = (t, c)
of a word's neighbours l, r) and from them the three-cell sum s = l + x + r = (t ^ x, c | (x &
t)): 5 operations a row. An output row's eight neighbours are n = s(above) + s(below) + (t,
c)(its own row), three 2-bit numbers added mod 8 by two full adders (n0 and carry k0; y = bit 1
parity, yc = its carry); n <= 8, so n in {2, 3} is (y ^ k0) & ~yc, and
  next = (n == 3) | (alive & n == 2) = (y ^ k0) & ~yc & (n0 | alive),
14 operations (xor, and, or, and-not); no scratch arrays and one store a word.

band_life, where nw % 8 == 0 (nx a multiple of 512): down the rows, eight words a vector
(partival.reference.automata.simd.u64x8), a strip of two vectors at a time over a sub-band of
SUBBAND rows, the sums of the rows above, at and below the output row held in registers from
row to row: each row loaded (3 vectors) and summed once, so a word costs 5 + 14 = 19
operations; the ghosts written from the registers where one strip holds the row, else after
each sub-band. Against the loop-vectorised groups of
band_rows below (measured on the AMD EPYC of this project's machine, one thread, AVX-512):
1024^2 1.5-1.9 against 0.6-0.7 words a cycle, 4096^2 (in L3) 1.1-1.25 against 0.8-0.95.
band_rows (any nw): groups of four output rows, one loop over the words reading the six rows
j - 1 .. j + 4, each row's sums serving the three output rows that need them, (5 x 6 + 14 x 4) / 4
= 21.5 operations a word. Threads (bitpack.run_threaded) run `generations_shared` on bands of
rows without the GIL, meeting at a barrier inside the compiled loop after every generation: no
second, parallel compile.

tile_life: the same sweep on the vector-strided rows of the temporal-blocking tiles (tiles_pass,
nw % 64 == 0): a word's row neighbours one vector away, aligned loads, rows moved in and out of a
tile by 8 x 8 word transposes.

Any other outer-totalistic rule (band_rule) acts on the 9-sum s = n + alive (born when s in B,
survives when s - 1 in S): each row's horizontal sums once into a ring of three rows, then the
4-bit sum by carry-save adders and a multiplexer tree on the two rule masks (slower, same
result).
"""
from __future__ import annotations

import numba as nb
import numpy as np

from .simd import (ghost_left, ghost_right, lane, load_acquire, prefetch_read, prefetch_write, sched_yield, store_release,
                   transpose8, vload, vstore)

ONE, S63 = np.uint64(1), np.uint64(63)
FAST = dict(fastmath=True, boundscheck=False, error_model="numpy")


@nb.njit(cache=True, **FAST)
def ghost_row(fd, d, NW):
    """The ghost words of the row starting at flat word d: d = rotl(word d + nw), d + nw + 1 =
    rotr(word d + 1) (unsigned indices: no negative-index test)."""
    w = fd[d + NW]
    fd[d] = (w << ONE) | (w >> S63)
    w = fd[d + ONE]
    fd[d + NW + ONE] = (w >> ONE) | (w << S63)


@nb.njit(cache=True, **FAST)
def row_sums(l, x, r):
    """(t, c, s0, s1): (t, c) = l + r, (s0, s1) = l + x + r, bitwise (words or u64x8 vectors)."""
    t = l ^ r
    c = l & r
    return t, c, t ^ x, c | (x & t)


@nb.njit(cache=True, **FAST)
def sums(fs, o):
    """(t, c, s0, s1, x) at flat word o: x the word, l, r its neighbour words."""
    x = fs[o]
    t, c, s0, s1 = row_sums(fs[o - ONE], x, fs[o + ONE])
    return t, c, s0, s1, x


@nb.njit(cache=True, **FAST)
def full_add(a, b, c):
    """(sum, carry) of three bits, bitwise: the carry-save adder both rules' sums are made of."""
    u = a ^ b
    return u ^ c, (a & b) | (c & u)


@nb.njit(cache=True, **FAST)
def life(a0, a1, t, c, x, b0, b1):
    """B3/S23 from the 3-cell sums (a0, a1) above and (b0, b1) below, the 2-cell sum (t, c) of
    the row's own neighbours and the cells x: n = a + b + (t, c) mod 8 (n <= 8), next =
    (n in {2, 3}) & (n0 | alive)."""
    n0, k0 = full_add(a0, b0, t)
    y, yc = full_add(a1, b1, c)
    return (y ^ k0) & ~yc & (n0 | x)


@nb.njit(cache=True, inline="always", **FAST)
def group4(fs, fd, om, o0, o4, NW):
    """Output rows at flat offsets o0 + i W (i < 4; W = nw + 2) from the rows above (om),
    o0 + i W and below (o4), one loop over the words, then their ghosts."""
    W = NW + ONE + ONE
    o1, o2, o3 = o0 + W, o0 + W + W, o0 + W + W + W
    for k in range(ONE, NW + ONE):
        _, _, A0, A1, _ = sums(fs, om + k)
        t0, c0, P0, P1, x0 = sums(fs, o0 + k)
        t1, c1, Q0, Q1, x1 = sums(fs, o1 + k)
        fd[o0 + k] = life(A0, A1, t0, c0, x0, Q0, Q1)
        t2, c2, R0, R1, x2 = sums(fs, o2 + k)
        fd[o1 + k] = life(P0, P1, t1, c1, x1, R0, R1)
        t3, c3, S0, S1, x3 = sums(fs, o3 + k)
        fd[o2 + k] = life(Q0, Q1, t2, c2, x2, S0, S1)
        _, _, B0, B1, _ = sums(fs, o4 + k)
        fd[o3 + k] = life(R0, R1, t3, c3, x3, B0, B1)
    for d in (o0, o1, o2, o3):
        ghost_row(fd, d, NW)


@nb.njit(cache=True, inline="always", **FAST)
def group1(fs, fd, om, o0, o1, NW):
    """One output row at o0 from the rows at om (above) and o1 (below)."""
    for k in range(ONE, NW + ONE):
        _, _, A0, A1, _ = sums(fs, om + k)
        t0, c0, _, _, x0 = sums(fs, o0 + k)
        _, _, B0, B1, _ = sums(fs, o1 + k)
        fd[o0 + k] = life(A0, A1, t0, c0, x0, B0, B1)
    ghost_row(fd, o0, NW)


@nb.njit(cache=True, **FAST)
def band_rows(src, dst, j0, j1):
    """Rows j0 <= j < j1 of dst = one B3/S23 generation of src ((ny, nw + 2) words each), in
    groups of four rows (the rest one at a time), the loops over the words vectorised by the
    compiler; rows above and below wrap. Any nw (band_life takes it where nw % 8 == 0)."""
    ny, w = src.shape
    NW, UW = np.uint64(w - 2), np.uint64(w)
    fs, fd = src.reshape(ny * w), dst.reshape(ny * w)
    j = j0
    while j + 4 <= j1:
        group4(fs, fd, np.uint64((j - 1) % ny) * UW, np.uint64(j) * UW, np.uint64((j + 4) % ny) * UW, NW)
        j += 4
    while j < j1:
        group1(fs, fd, np.uint64((j - 1) % ny) * UW, np.uint64(j) * UW, np.uint64((j + 1) % ny) * UW, NW)
        j += 1


# --- B3/S23 down the rows, eight words a vector (simd.u64x8) ------------------------------------

EIGHT = np.uint64(8)
SUBBAND = 64  # rows a strip goes down before the next strip: the band's rows stay in L1/L2
# Beyond the last-level cache (both buffers above this many bytes) each strip prefetches the words
# it will read and write one sub-band later: without it the sub-band's first strip waits on memory
# a row at a time (its loads a row apart, which the hardware prefetchers here do not run ahead
# of). Measured, one thread, the same code with and without: 16384^2 (64.5 MiB) 1.24-1.36x;
# 8192^2 (17 MiB, in L3) 1.06x; 4096^2 (4.1 MiB) 0.73x: the hints only cost there
# (docs/automata.md). 32 MiB: this machine's L3, as bitpack.BLOCK_ABOVE.
PREFETCH_ABOVE = 32 * 2 ** 20
O15 = np.uint64(15)


@nb.njit(cache=True, **FAST)
def vsums(fs, o, D):
    """(t, c, s0, s1, x) of the vector of words o .. o + 7, its neighbours the vectors D words
    to the left and right: D = 1 in the word-strided lattice (unaligned loads: measured faster
    here than lane shuffles), 8 in the vector-strided tiles of tile_life (aligned loads)."""
    x = vload(fs, o)
    t, c, s0, s1 = row_sums(vload(fs, o - D), x, vload(fs, o + D))
    return t, c, s0, s1, x


@nb.njit(cache=True, inline="always", **FAST)
def put(fd, d, k, v, first, last, NW):
    """Output vector v at word k of the row at flat word d, and the row's ghost words from it
    when it holds word 1 (first: word nw + 1 = rotr(word 1)) or word nw (last: word 0 =
    rotl(word nw)): from the register, since a lane read back from the vector just stored
    waits for the store (measured 2x slower at 1024^2); first and last are constants of the
    call, so the other strips compile without them."""
    vstore(fd, d + k, v)
    if first:
        w = lane(v, 0)
        fd[d + NW + ONE] = (w << S63) | (w >> ONE)
    if last:
        w = lane(v, 7)
        fd[d] = (w >> S63) | (w << ONE)


@nb.njit(cache=True, **FAST)
def below(j, ny):
    return j + 1 if j + 1 < ny else 0


@nb.njit(cache=True, **FAST)
def ahead(fs, fd, r, k, UW, stop):
    """Prefetch words k .. k + 15 of the row at flat word r + SUBBAND rows (three cache lines, to
    be read in fs and written in fd), if that row is before row `stop` (the band's end: a thread
    does not ask for the lines another thread is writing)."""
    b = r + k + np.uint64(SUBBAND) * UW
    if b + O15 < np.uint64(stop) * UW:
        prefetch_read(fs, b)
        prefetch_read(fs, b + EIGHT)
        prefetch_read(fs, b + O15)
        prefetch_write(fd, b)
        prefetch_write(fd, b + EIGHT)
        prefetch_write(fd, b + O15)


@nb.njit(cache=True, **FAST)
def vrow2(fs, o, D):
    """vsums of the two vectors at words o and o + 8."""
    return vsums(fs, o, D) + vsums(fs, o + EIGHT, D)


@nb.njit(cache=True, inline="always", **FAST)
def strip2(fs, fd, k, jm, j0, j1, ny, UW, NW, first, last, D, pf=False, stop=0):
    """Output rows j0 <= j < j1 of the two vectors at words k and k + 8 (first: k = 1; last: k + 15
    = nw), going down the rows with the sums of the rows above (A, a), at (t c x P, u d y p) and
    below in registers: each row loaded and summed once. Unrolled by three, so that the window
    moves by renaming registers rather than copying them; jm is the row above j0; D the distance
    of a word's row neighbours (vsums); pf: prefetch the next sub-band's words before row stop
    (ahead)."""
    _, _, A0, A1, _, _, _, a0, a1, _ = vrow2(fs, np.uint64(jm) * UW + k, D)
    t, c, P0, P1, x, u, d, p0, p1, y = vrow2(fs, np.uint64(j0) * UW + k, D)
    j = j0
    while j + 3 <= j1:
        r = np.uint64(j) * UW
        if pf:
            ahead(fs, fd, r, k, UW, stop)
            ahead(fs, fd, r + UW, k, UW, stop)
            ahead(fs, fd, r + UW + UW, k, UW, stop)
        tq, cq, Q0, Q1, xq, uq, dq, q0, q1, yq = vrow2(fs, np.uint64(below(j, ny)) * UW + k, D)
        put(fd, r, k, life(A0, A1, t, c, x, Q0, Q1), first, False, NW)
        put(fd, r, k + EIGHT, life(a0, a1, u, d, y, q0, q1), False, last, NW)
        tr, cr, R0, R1, xr, ur, dr, r0, r1, yr = vrow2(fs, np.uint64(below(j + 1, ny)) * UW + k, D)
        put(fd, r + UW, k, life(P0, P1, tq, cq, xq, R0, R1), first, False, NW)
        put(fd, r + UW, k + EIGHT, life(p0, p1, uq, dq, yq, r0, r1), False, last, NW)
        t, c, S0, S1, x, u, d, s0, s1, y = vrow2(fs, np.uint64(below(j + 2, ny)) * UW + k, D)
        put(fd, r + UW + UW, k, life(Q0, Q1, tr, cr, xr, S0, S1), first, False, NW)
        put(fd, r + UW + UW, k + EIGHT, life(q0, q1, ur, dr, yr, s0, s1), False, last, NW)
        A0, A1, a0, a1, P0, P1, p0, p1 = R0, R1, r0, r1, S0, S1, s0, s1
        j += 3
    while j < j1:
        r = np.uint64(j) * UW
        tn, cn, N0, N1, xn, un, dn, n0, n1, yn = vrow2(fs, np.uint64(below(j, ny)) * UW + k, D)
        put(fd, r, k, life(A0, A1, t, c, x, N0, N1), first, False, NW)
        put(fd, r, k + EIGHT, life(a0, a1, u, d, y, n0, n1), False, last, NW)
        A0, A1, a0, a1 = P0, P1, p0, p1
        t, c, P0, P1, x, u, d, p0, p1, y = tn, cn, N0, N1, xn, un, dn, n0, n1, yn
        j += 1


@nb.njit(cache=True, inline="always", **FAST)
def strip1(fs, fd, k, jm, j0, j1, ny, UW, NW, first, last):
    """The same for one vector at word k (a row of one vector, or the odd last one)."""
    _, _, A0, A1, _ = vsums(fs, np.uint64(jm) * UW + k, ONE)
    t, c, P0, P1, x = vsums(fs, np.uint64(j0) * UW + k, ONE)
    for j in range(j0, j1):
        tn, cn, N0, N1, xn = vsums(fs, np.uint64(below(j, ny)) * UW + k, ONE)
        put(fd, np.uint64(j) * UW, k, life(A0, A1, t, c, x, N0, N1), first, last, NW)
        A0, A1 = P0, P1
        t, c, P0, P1, x = tn, cn, N0, N1, xn


@nb.njit(cache=True, **FAST)
def band_life(src, dst, j0, j1):
    """Rows j0 <= j < j1 of dst = one B3/S23 generation of src ((ny, nw + 2) words each; rows
    above and below wrap). Where nw % 8 == 0, in sub-bands of SUBBAND rows, each swept strip by
    strip (two vectors wide) down its rows: per output word 3 loads (2 unaligned), 19 bitwise
    ops (5 for its row's sums, 14 for the rule) and 1 store, nothing recomputed; the ghosts
    from the strip's registers where one strip holds the whole row (nw = 16: the row's cost
    there), else from the words written, after each sub-band; beyond the caches (PREFETCH_ABOVE)
    the strips prefetch the next sub-band. Four strip variants inlined (the two-vector strip
    holding both row ends, the inner strip without and with the prefetch, the odd one-vector
    strip; `generations` compiles in 12.4-13.5 s with them, 9.3-9.6 s with the first three): numba took
    38 s to compile six (a variant for each strip with a row end). Only the strips
    and put are inlined in numba's IR (inline="always": their constant row-end flags fold); the
    small helpers (sums, life, ghost_row, ...) are plain compiled functions that LLVM inlines,
    to the same machine code (each opcode of band_life's assembly within two of its count before),
    in 13-14.5 s of compilation instead of 27-33 s (numba's IR inlining copied and typed their
    bodies again at every call site). Otherwise band_rows."""
    ny, w = src.shape
    if (w - 2) % 8:
        band_rows(src, dst, j0, j1)
        return
    NW, UW = np.uint64(w - 2), np.uint64(w)
    fs, fd = src.reshape(ny * w), dst.reshape(ny * w)
    nv = (w - 2) // 8  # vectors a row
    beyond = 16 * ny * w > PREFETCH_ABOVE  # both buffers beyond the caches: prefetch (PREFETCH_ABOVE)
    for jb in range(j0, j1, SUBBAND):
        je = min(jb + SUBBAND, j1)
        jm = jb - 1 if jb > 0 else ny - 1
        if nv == 2:  # 1024 columns: one strip holds both row ends, the ghosts from its registers
            strip2(fs, fd, ONE, jm, jb, je, ny, UW, NW, True, True, ONE)
            continue
        m = 0
        while m + 2 <= nv:
            if beyond:
                strip2(fs, fd, np.uint64(1 + 8 * m), jm, jb, je, ny, UW, NW, False, False, ONE, True, j1)
            else:
                strip2(fs, fd, np.uint64(1 + 8 * m), jm, jb, je, ny, UW, NW, False, False, ONE)
            m += 2
        if m < nv:
            strip1(fs, fd, np.uint64(1 + 8 * m), jm, jb, je, ny, UW, NW, False, False)
        for j in range(jb, je):  # the ghosts, from the words written (a few operations a row)
            d = np.uint64(j) * UW
            ghost_row(fd, d, NW)


# --- any outer-totalistic rule ------------------------------------------------------------------

@nb.njit(cache=True, inline="always", **FAST)
def mux(c, a, b):
    """c ? a : b, bitwise."""
    return b ^ (c & (a ^ b))


@nb.njit(cache=True, inline="always", **FAST)
def hsum(row, s0, s1):
    """(s0, s1)[k]: bits of the sum of each cell and its two row neighbours, k = 1 .. nw (row
    (nw + 2,) with its ghosts: no wrap test)."""
    for k in range(1, row.shape[0] - 1):
        s0[k], s1[k] = full_add(row[k - 1], row[k], row[k + 1])


@nb.njit(cache=True, inline="always", **FAST)
def nine_sum(a0, a1, b0, b1, c0, c1):
    """4 bits (x0, h0, h1, h2) of the sum of three 2-bit numbers (carry-save adders)."""
    x0, k0 = full_add(a0, b0, c0)
    y0, y1 = full_add(a1, b1, c1)
    h0 = y0 ^ k0
    cr = y0 & k0
    return x0, h0, y1 ^ cr, y1 & cr


@nb.njit(cache=True, inline="always", **FAST)
def rule_of(x0, h0, h1, h2, m):
    """m[s] for the 9-sum s = x0 + 2 h0 + 4 h1 + 8 h2, bitwise; m: (10,) uint64, 0 or ~0."""
    lo = mux(h1, mux(h0, mux(x0, m[7], m[6]), mux(x0, m[5], m[4])),
             mux(h0, mux(x0, m[3], m[2]), mux(x0, m[1], m[0])))
    return mux(h2, mux(x0, m[9], m[8]), lo)


@nb.njit(cache=True, inline="always", **FAST)
def row_rule(a0, a1, b0, b1, c0, c1, mid, out, born, keep):
    """Any outer-totalistic rule: alive ? keep[s] : born[s], words 1 .. nw, then the ghosts."""
    nw = mid.shape[0] - 2
    for k in range(1, nw + 1):
        x0, h0, h1, h2 = nine_sum(a0[k], a1[k], b0[k], b1[k], c0[k], c1[k])
        out[k] = mux(mid[k], rule_of(x0, h0, h1, h2, keep), rule_of(x0, h0, h1, h2, born))
    ghost_row(out, np.uint64(0), np.uint64(nw))


@nb.njit(cache=True, **FAST)
def band_rule(src, dst, j0, j1, buf, born, keep):
    """The same for any outer-totalistic rule (masks born, keep over the 9-sum); buf (3, 2,
    nw + 2) the ring of the three rows' horizontal sums."""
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
    """Rows j0 <= j < j1 of dst = one generation of src (the rule's branch taken once a band);
    buf (3, 2, nw + 2) scratch of the general rule."""
    if special:
        band_life(src, dst, j0, j1)
    else:
        band_rule(src, dst, j0, j1, buf, born, keep)


# --- vector-strided tiles (temporal blocking of B3/S23, nw % 64 == 0) --------------------------
# A tile row is (8 ghost words, nw words, 8 ghost words), its words vector-strided: word 8 + 8 v +
# l holds the lattice's word 1 + l nv + v (nv = nw / 8 vectors a row), i.e. bit b of lane l of
# vector v is column b nw + l nv + v. A cell's row neighbours are then the same bit and lane of
# vectors v - 1 and v + 1, aligned loads with no word shared between vectors (the lattice's
# word-strided rows need two unaligned loads a vector, each across two cache lines at 16384
# columns), and the row ends meet through two ghost vectors (simd.ghost_left / ghost_right).
# Measured on a tile of 144 x 16384 (16 generations, one thread): the sweep 0.096 against
# 0.128 ms a pass, the copies in and out (8 x 8 transposes) 0.013 against 0.0075 ms.

@nb.njit(cache=True, **FAST)
def tile_life(src, dst, j0, j1):
    """band_life on vector-strided tile rows ((L, nw + 16) words): strips of two vectors down
    sub-bands of SUBBAND rows, then each row's ghost vectors from its first and last vectors."""
    ny, w = src.shape
    NW, UW = np.uint64(w - 16), np.uint64(w)
    fs, fd = src.reshape(ny * w), dst.reshape(ny * w)
    nv = (w - 16) // 8
    for jb in range(j0, j1, SUBBAND):
        je = min(jb + SUBBAND, j1)
        jm = jb - 1 if jb > 0 else ny - 1
        for m in range(0, nv, 2):
            strip2(fs, fd, np.uint64(8 + 8 * m), jm, jb, je, ny, UW, NW, False, False, EIGHT)
        for j in range(jb, je):
            d = np.uint64(j) * UW
            vstore(fd, d, ghost_left(vload(fd, d + NW)))
            vstore(fd, d + EIGHT + NW, ghost_right(vload(fd, d + EIGHT)))


@nb.njit(cache=True, **FAST)
def tile_row_in(fa, A, fx, X, NW, NV):
    """The lattice row at flat word A (its left ghost) into the tile row at flat word X: the
    words by 8 x 8 transposes, the ghost vectors from the lattice's words and ghosts."""
    for v in range(0, NV, EIGHT):
        transpose8(fa, A + ONE + v, NV, fx, X + EIGHT + EIGHT * v, EIGHT)
    fx[X] = fa[A]
    for l in range(ONE, EIGHT):
        fx[X + l] = fa[A + l * NV]
        fx[X + EIGHT + NW + l - ONE] = fa[A + ONE + l * NV]
    fx[X + EIGHT + NW + EIGHT - ONE] = fa[A + NW + ONE]


@nb.njit(cache=True, **FAST)
def tile_row_out(fx, X, fa, A, NW, NV):
    """The tile row at flat word X back into the lattice row at A, with its two ghost words."""
    for v in range(0, NV, EIGHT):
        transpose8(fx, X + EIGHT + EIGHT * v, EIGHT, fa, A + ONE + v, NV)
    fa[A] = fx[X]
    fa[A + NW + ONE] = fx[X + EIGHT + NW + EIGHT - ONE]


@nb.njit(cache=True, nogil=True)
def tiles_pass(a, b, m, i_lo, i_hi, band_rows, born, keep, special, buf, x, y):
    """m generations of rows i_lo <= i < i_hi of a into b by temporal blocking (Wellein et al.
    2009): each tile of band_rows rows and m rows of halo a side is copied into x, y ((band_rows
    + 2 depth, nw + 2) words, depth >= m; or (band_rows + 2 depth, nw + 16), vector-strided, for
    B3/S23: tile_life), advanced m generations there, the valid rows shrinking by one a side a
    generation (the tile's own wrap-around makes its edge rows wrong; they are never copied
    back), and its band copied back: the lattice streams from memory once for m generations, the
    tile from the caches."""
    ny, w = a.shape
    vector = x.shape[1] == w + 14
    NW, UW, XW = np.uint64(w - 2), np.uint64(w), np.uint64(x.shape[1])
    fa, fb, fx = a.reshape(ny * w), b.reshape(ny * w), x.reshape(x.size)
    for i0 in range(i_lo, i_hi, band_rows):
        own = min(band_rows, i_hi - i0)
        L = own + 2 * m
        for l in range(L):
            r = (i0 - m + l) % ny
            if vector:
                tile_row_in(fa, np.uint64(r) * UW, fx, np.uint64(l) * XW, NW, NW // EIGHT)
            else:
                for k in range(w):
                    x[l, k] = a[r, k]
        p, q = x[:L], y[:L]
        for s in range(m):
            if vector:
                tile_life(p, q, s + 1, L - s - 1)
            else:
                band(p, q, s + 1, L - s - 1, born, keep, special, buf)
            p, q = q, p
        fp = p.reshape(p.size)
        for l in range(m, m + own):
            r = (i0 - m + l) % ny
            if vector:
                tile_row_out(fp, np.uint64(l) * XW, fb, np.uint64(r) * UW, NW, NW // EIGHT)
            else:
                for k in range(w):
                    b[r, k] = p[l, k]


@nb.njit(cache=True, nogil=True)
def generations(a, b, n, born, keep, special, buf):
    """n generations of `band` over every row, a and b swapping: one compiled call for all of
    them (a generation of a 1024^2 lattice takes about 3 us, less than a call from
    Python). Returns (current, spare)."""
    top = np.int64(0)  # not the literal 0: band's other callers pass an int64, one compile serves all
    for _ in range(n):
        band(a, b, top, a.shape[0], born, keep, special, buf)
        a, b = b, a
    return a, b


# --- threads sharing the lattice: a barrier inside the compiled loop ------------------------------

SPINS = 256  # rounds a waiting thread spins before it yields the core (a shared machine)


@nb.njit(cache=True, nogil=True)
def wait_all(flags, g):
    """Return once every flags[k] >= g (acquire: the rows each thread wrote before its flag
    are then visible)."""
    for k in range(flags.shape[0]):
        spins = 0
        while load_acquire(flags, k) < g:
            spins += 1
            if spins >= SPINS:
                sched_yield()
                spins = 0


@nb.njit(cache=True, nogil=True)
def generations_shared(a, b, g0, n, j0, j1, born, keep, special, buf, flags, me):
    """Generations g0 + 1 .. g0 + n of rows j0 <= j < j1, one of several threads sharing a and b:
    after each generation the thread publishes its number in flags[me] (release) and waits
    until every thread's flag has reached it, so no row is read before the generation that
    writes it is complete, nor overwritten while a neighbour still reads it. A Python barrier
    costs tens of microseconds, more than a 1024^2 generation (about 3 us). Returns (current,
    spare)."""
    for g in range(g0 + 1, g0 + n + 1):
        band(a, b, j0, j1, born, keep, special, buf)
        store_release(flags, me, np.uint64(g))
        wait_all(flags, np.uint64(g))
        a, b = b, a
    return a, b
