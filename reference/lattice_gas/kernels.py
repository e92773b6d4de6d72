"""numba kernels of the bit-sliced lattice gas (see partival.reference.lattice_gas.bits for the
algebra). Module-level so that numba caches the compiled code on disk (cache=True); this
package's __init__ does not import it, so only a bit-sliced run pays for numba.
"""
import types

import llvmlite.binding as llvm
import numpy as np
import numba as nb

from .rules import FORCE_STREAM, WALL_STREAM

# The flat word loop reads 6-7 planes of one array and writes 6-7 planes of another: LLVM can
# only vectorise it behind run-time overlap checks (about 50 pointer pairs), more than its
# default limit of 8 allows. Raise the limits (process-wide LLVM options; they decide only
# whether a checked vector version of a loop is emitted, never what any loop computes).
for _opt in ("-runtime-memory-check-threshold=256", "-vectorize-memory-check-threshold=256",
             "-memory-check-merge-threshold=256"):
    llvm.set_option("", _opt)

C1, C2, C3 = np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB), np.uint64(0x9E3779B97F4A7C15)
CI = np.uint64(0xD1B54A32D192ED03)
ONE, Z = np.uint64(1), np.uint64(0)
# the sweeps' stream and collide flags and first time as typed values, not literals: numba compiles
# a callee once for each combination of literal arguments (item_tri four times, each sweep three)
NO, YES, T0 = np.bool_(False), np.bool_(True), np.int64(0)
S63, S30, S27, S31 = np.uint64(63), np.uint64(30), np.uint64(27), np.uint64(31)
ALL = np.uint64(0xFFFFFFFFFFFFFFFF)
ODD = np.uint64(0xAAAAAAAAAAAAAAAA)
M1, M2 = np.uint64(0x5555555555555555), np.uint64(0x3333333333333333)
M4, H01 = np.uint64(0x0F0F0F0F0F0F0F0F), np.uint64(0x0101010101010101)

@nb.njit(inline="always", cache=True)
def popc(x):
    """Number of set bits of a uint64 (SWAR)."""
    x = x - ((x >> ONE) & M1)
    x = (x & M2) + ((x >> np.uint64(2)) & M2)
    x = (x + (x >> np.uint64(4))) & M4
    return np.int64((x * H01) >> np.uint64(56))


@nb.njit(inline="always", cache=True)
def mix(z):
    z = z + C3
    z = (z ^ (z >> S30)) * C1
    z = (z ^ (z >> S27)) * C2
    return z ^ (z >> S31)

@nb.njit(cache=True)
def bern(idx, keys, s0, digits, ndig):
    if ndig == 0:
        return Z
    if digits[0] == 2:
        return ALL
    x = Z
    for k in range(ndig - 1, -1, -1):
        r = mix(idx * CI + keys[s0 + k])
        if digits[k] == 1:
            x = r | x
        else:
            x = r & x
    return x

@nb.njit(cache=True)
def pull(src, k, js, w, wm, wp, s):
    """Word w of link k pulled from row js shifted by s in {-1, 0, 1} sites (wm, wp: w -+ 1
    with wrap-around)."""
    v = src[k, js, w]
    if s == 1:
        return (v << ONE) | (src[k, js, wm] >> S63)
    if s == -1:
        return (v >> ONE) | (src[k, js, wp] << S63)
    return v


@nb.njit(inline="always", cache=True)
def shifts(s):
    """(left, right, mask of the lower word's carry, mask of the upper word's carry) for a pull
    by s in {-1, 0, 1} sites: pull = ((v << left) >> right) | (lower >> 63 & ml) | (upper << 63 & mu),
    branch-free so that the word loop vectorises."""
    if s == 1:
        return ONE, Z, ALL, Z
    if s == -1:
        return Z, ONE, Z, ALL
    return Z, Z, Z, Z


@nb.njit(cache=True)
def fhp_tri(n0, n1, n2, n3, n4, n5, n6, r, model):
    """Post-collision links of FHP-I (model 2) or FHP-II (model 3); any other model: no change."""
    if model < 2:
        return n0, n1, n2, n3, n4, n5, n6
    # axis a holds a head-on pair (d_a); o_a: anything on axis a
    o0, o1, o2 = n0 | n3, n1 | n4, n2 | n5
    d0 = n0 & n3 & ~(o1 | o2)
    d1 = n1 & n4 & ~(o0 | o2)
    d2 = n2 & n5 & ~(o0 | o1)
    # triple: one particle per axis, alternating links (n0 = n2 = n4)
    tr = (n0 ^ n3) & (n1 ^ n4) & (n2 ^ n5) & ~((n0 ^ n2) | (n2 ^ n4))
    nr = ~r
    f0 = tr | d0 | (r & d2) | (nr & d1)
    f1 = tr | d1 | (r & d0) | (nr & d2)
    f2 = tr | d2 | (r & d1) | (nr & d0)
    c0, c1, c2, c3, c4, c5 = n0 ^ f0, n1 ^ f1, n2 ^ f2, n3 ^ f0, n4 ^ f1, n5 ^ f2
    c6 = n6
    if model == 3:  # FHP-II: rest + single i <-> pair {i-1, i+1}
        e0, e1, e2, e3, e4, e5 = ~n0, ~n1, ~n2, ~n3, ~n4, ~n5
        nr6 = ~n6
        x0 = (n6 & n0 & e1 & e2 & e3 & e4 & e5) | (nr6 & n5 & n1 & e0 & e2 & e3 & e4)
        x1 = (n6 & n1 & e0 & e2 & e3 & e4 & e5) | (nr6 & n0 & n2 & e1 & e3 & e4 & e5)
        x2 = (n6 & n2 & e0 & e1 & e3 & e4 & e5) | (nr6 & n1 & n3 & e0 & e2 & e4 & e5)
        x3 = (n6 & n3 & e0 & e1 & e2 & e4 & e5) | (nr6 & n2 & n4 & e0 & e1 & e3 & e5)
        x4 = (n6 & n4 & e0 & e1 & e2 & e3 & e5) | (nr6 & n3 & n5 & e0 & e1 & e2 & e4)
        x5 = (n6 & n5 & e0 & e1 & e2 & e3 & e4) | (nr6 & n4 & n0 & e1 & e2 & e3 & e5)
        c0 ^= x0 | x1 | x5
        c1 ^= x1 | x2 | x0
        c2 ^= x2 | x3 | x1
        c3 ^= x3 | x4 | x2
        c4 ^= x4 | x5 | x3
        c5 ^= x5 | x0 | x4
        c6 = n6 ^ (x0 | x1 | x2 | x3 | x4 | x5)
    return c0, c1, c2, c3, c4, c5, c6


@nb.njit(cache=True)
def bern_span(out, g0, g1, goff, keys, s0, digits, ndig):
    """out[g] = bern(g + goff, keys, s0, digits, ndig) for g0 <= g < g1, the digit loop outside
    (same AND/OR ladder, same words, vectorised over g; goff: see flat_tri)."""
    fill = ALL if ndig > 0 and digits[0] == 2 else Z
    for g in range(g0, g1):
        out[np.uint64(g)] = fill
    if ndig == 0 or digits[0] == 2:
        return
    for k in range(ndig - 1, -1, -1):
        key, one = keys[s0 + k], digits[k] == 1
        for g in range(g0, g1):
            u = np.uint64(g)
            r = mix(np.uint64(g + goff) * CI + key)
            out[u] = (r | out[u]) if one else (r & out[u])


@nb.njit(inline="always", cache=True)
def at(g, o):
    """Flat index g + o as an unsigned integer: numba adds no negative-index wrap-around, which
    would turn every load of the vector loop into a gather."""
    return np.uint64(g + o)


@nb.njit(inline="always", cache=True)
def pull_flat(s2, k, g, o, sh):
    """Word g of plane k pulled from flat position g + o, shifted by the pull's sh = shifts(s)
    (branch-free, so that the flat loop vectorises)."""
    sl, sr, ml, mu = sh
    return (((s2[k, at(g, o)] << sl) >> sr) | ((s2[k, at(g, o - 1)] >> S63) & ml)
            | ((s2[k, at(g, o + 1)] << S63) & mu))


@nb.njit(cache=True)
def flat_tri(s2, d2, a2, g0, g1, goff, off, sh, model, chir, ralt, key, rest, nf):
    """Flat positions g0 <= g < g1 of one block of stored rows (no solid or moving site): pull
    link k from g + off[k] (its source row, same parity everywhere in the block, so one shift
    sh[k]), collide, force (bits a2[0, g]), store at g of d2. s2, d2: (nbits, rows x (nw + 2))
    flat planes; ghost positions inside the range get values that ghosts() overwrites. goff:
    the counter of the random streams is g + goff (0 on the lattice's own planes; a tile of
    temporal blocking holds rows elsewhere, see tile)."""
    for g in range(g0, g1):
        n0, n1, n2 = pull_flat(s2, 0, g, off[0], sh[0]), pull_flat(s2, 1, g, off[1], sh[1]), pull_flat(s2, 2, g, off[2], sh[2])
        n3, n4, n5 = pull_flat(s2, 3, g, off[3], sh[3]), pull_flat(s2, 4, g, off[4], sh[4]), pull_flat(s2, 5, g, off[5], sh[5])
        n6 = s2[6, at(g, 0)] if rest else Z
        r = mix(np.uint64(g + goff) * CI + key) if chir == 0 else ralt
        c0, c1, c2, c3, c4, c5, c6 = fhp_tri(n0, n1, n2, n3, n4, n5, n6, r, model)
        if nf > 0:
            m = c3 & ~c0 & a2[0, at(g, 0)]
            c3, c0 = c3 ^ m, c0 ^ m
        u = at(g, 0)
        d2[0, u], d2[1, u], d2[2, u], d2[3, u], d2[4, u], d2[5, u] = c0, c1, c2, c3, c4, c5
        if rest:
            d2[6, u] = c6


@nb.njit(cache=True)
def flat_sq(s2, d2, a2, g0, g1, off, sh, nf):
    """HPP's flat_tri: pull, pair flip, forcing (2 -> 0)."""
    for g in range(g0, g1):
        n0, n1 = pull_flat(s2, 0, g, off[0], sh[0]), pull_flat(s2, 1, g, off[1], sh[1])
        n2, n3 = pull_flat(s2, 2, g, off[2], sh[2]), pull_flat(s2, 3, g, off[3], sh[3])
        pr = (n0 & n2 & ~n1 & ~n3) | (n1 & n3 & ~n0 & ~n2)
        c0, c1, c2, c3 = n0 ^ pr, n1 ^ pr, n2 ^ pr, n3 ^ pr
        if nf > 0:
            m = c2 & ~c0 & a2[0, at(g, 0)]
            c2, c0 = c2 ^ m, c0 ^ m
        u = at(g, 0)
        d2[0, u], d2[1, u], d2[2, u], d2[3, u] = c0, c1, c2, c3


@nb.njit(cache=True)
def ghosts(a, s):
    """Ghost words of stored row s of every plane: word 0 = word nw, word nw + 1 = word 1."""
    nw = a.shape[2] - 2
    for k in range(a.shape[0]):
        a[k, s, 0] = a[k, s, nw]
        a[k, s, nw + 1] = a[k, s, 1]


@nb.njit(cache=True)
def ghost_rows(a, nblk):
    """Ghost rows of every block of stored rows (see bits): the first copies the
    block's last row, the last its first row (the periodic wrap in y)."""
    h = a.shape[1] // nblk - 2
    for b in range(nblk):
        r0 = b * (h + 2)
        for k in range(a.shape[0]):
            for w in range(a.shape[2]):
                a[k, r0, w] = a[k, r0 + h, w]
                a[k, r0 + h + 1, w] = a[k, r0 + 1, w]


@nb.njit(cache=True)
def row_counts(src, dst, s, j, off, nlinks, counts):
    """counts[0, k, j] += particles pulled into row j on link k (a periodic shift of its source
    row s + off[k], so that row's count), counts[1, k, j] += particles of stored row s of dst."""
    nw = src.shape[2] - 2
    for k in range(nlinks):
        p = 0
        q = 0
        for w in range(1, nw + 1):
            p += popc(src[k, s + off[k], w])
            q += popc(dst[k, s, w])
        counts[0, k, j] += p
        counts[1, k, j] += q


@nb.njit(cache=True)
def item_tri(src, dst, s2, d2, a2, q, t, stream, collide, model, chir, keys, solid, moving,
             fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, work):
    """Work item q of a sweep (see _sweep_tri): one compiled function that the serial and the
    threaded sweeps both call, so that the parallel build's loop body stays small (numba's
    parfor passes on the whole inlined body took minutes to compile)."""
    nbits, W = src.shape[0], src.shape[2]
    nw = W - 2
    nblk = offs.shape[0]
    kind, b, sa, se, ja, goff = work[q, 0], work[q, 1], work[q, 2], work[q, 3], work[q, 4], work[q, 5]
    acc = acc and work[q, 6] != 0
    o0 = o1 = o2 = o3 = o4 = o5 = 0
    x0 = x1 = x2 = x3 = x4 = x5 = 0
    if stream:
        o0, o1, o2, o3, o4, o5 = offs[b, 0], offs[b, 1], offs[b, 2], offs[b, 3], offs[b, 4], offs[b, 5]
        x0, x1, x2, x3, x4, x5 = dxs[b, 0], dxs[b, 1], dxs[b, 2], dxs[b, 3], dxs[b, 4], dxs[b, 5]
    off = (o0, o1, o2, o3, o4, o5, 0)
    if kind == 0 and collide:
        g0, g1 = sa * W + 1, (se - 1) * W + nw + 1
        sh = (shifts(x0), shifts(x1), shifts(x2), shifts(x3), shifts(x4), shifts(x5))
        ralt = ODD if (b + t) % 2 == 0 else ~ODD  # every row of block b has parity b
        offw = (o0 * W, o1 * W, o2 * W, o3 * W, o4 * W, o5 * W)
        if nf > 0:
            bern_span(a2[0], g0, g1, goff, keys, FORCE_STREAM, fdig, nf)
        if model == 2 and not rest and nf == 0:  # FHP-I: flags as constants
            flat_tri(s2, d2, a2, g0, g1, goff, offw, sh, 2, chir, ralt, keys[0], False, 0)
        else:
            flat_tri(s2, d2, a2, g0, g1, goff, offw, sh, model, chir, ralt, keys[0], rest, nf)
        for s in range(sa, se):
            ghosts(dst, s)
            if acc:
                row_counts(src, dst, s, ja + nblk * (s - sa), off, nbits, counts)
    word_rows = sa if kind == 0 and collide else se  # the word loop: walls, or no collision
    for s in range(sa, word_rows):
        j = ja + nblk * (s - sa)
        r0, r1, r2, r3, r4, r5 = s + o0, s + o1, s + o2, s + o3, s + o4, s + o5
        for w in range(1, nw + 1):
            wm, wp = w - 1, w + 1
            n0 = pull(src, 0, r0, w, wm, wp, x0)
            n1 = pull(src, 1, r1, w, wm, wp, x1)
            n2 = pull(src, 2, r2, w, wm, wp, x2)
            n3 = pull(src, 3, r3, w, wm, wp, x3)
            n4 = pull(src, 4, r4, w, wm, wp, x4)
            n5 = pull(src, 5, r5, w, wm, wp, x5)
            n6 = src[6, s, w] if rest else Z
            if collide:
                idx = np.uint64(s * W + w + goff)
                if chir == 0:
                    r = mix(idx * CI + keys[0])
                elif (j + t) % 2 == 0:
                    r = ODD
                else:
                    r = ~ODD
                c0, c1, c2, c3, c4, c5, c6 = fhp_tri(n0, n1, n2, n3, n4, n5, n6, r, model)
                sw = solid[j, w - 1]
                fl = ~sw
                if sw != Z:
                    c0, c3 = (c0 & fl) | (n3 & sw), (c3 & fl) | (n0 & sw)
                    c1, c4 = (c1 & fl) | (n4 & sw), (c4 & fl) | (n1 & sw)
                    c2, c5 = (c2 & fl) | (n5 & sw), (c5 & fl) | (n2 & sw)
                    c6 = (c6 & fl) | (n6 & sw)
                if nf > 0:
                    m = c3 & ~c0 & fl & bern(idx, keys, FORCE_STREAM, fdig, nf)
                    c3, c0 = c3 ^ m, c0 ^ m
                if nwd > 0:
                    mv = moving[j, w - 1] & bern(idx, keys, WALL_STREAM, wdig, nwd)
                    m = c2 & ~c1 & mv
                    c2, c1 = c2 ^ m, c1 ^ m
                    m = c4 & ~c5 & mv
                    c4, c5 = c4 ^ m, c5 ^ m
                n0, n1, n2, n3, n4, n5, n6 = c0, c1, c2, c3, c4, c5, c6
            dst[0, s, w], dst[1, s, w], dst[2, s, w] = n0, n1, n2
            dst[3, s, w], dst[4, s, w], dst[5, s, w] = n3, n4, n5
            if rest:
                dst[6, s, w] = n6
        ghosts(dst, s)
        if acc and collide:
            row_counts(src, dst, s, j, off, nbits, counts)


def _sweep_tri(src, dst, t, stream, collide, model, chir, keys, solid, moving,
              fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, aux, work):
    """One sweep of the triangular lattice over stored planes src, dst (nbits, ny + 4, nw + 2)
    (bits: two blocks of rows, even then odd, each between two ghost rows; ghost
    words 0 and nw + 1 in every row): pull (stream) and collide into dst, refresh dst's ghost
    words (the caller refreshes the ghost rows). work[q] = (kind, block b, first stored row,
    end, first real row, counter offset, counted): kind 0 a run of rows without solid or moving sites, done by the
    vectorised flat loop; kind 1 rows done word by word with walls and the moving drive.
    offs[b, k], dxs[b, k]: stored-row offset and column shift of link k's source for block b."""
    nbits, ns, W = src.shape
    s2 = src.reshape(nbits, ns * W)
    d2 = dst.reshape(nbits, ns * W)
    a2 = aux.reshape(aux.shape[0], ns * W)
    for q in nb.prange(work.shape[0]):  # q: unsigned in a parfor, int64 in a loop: one signature
        item_tri(src, dst, s2, d2, a2, np.int64(q), t, stream, collide, model, chir, keys, solid, moving,
                 fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, work)


@nb.njit(cache=True)
def item_sq(src, dst, s2, d2, a2, q, t, stream, collide, model, chir, keys, solid, moving,
            fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, work):
    """Work item q of a sweep (see _sweep_sq): one compiled function that the serial and the
    threaded sweeps both call, so that the parallel build's loop body stays small (numba's
    parfor passes on the whole inlined body took minutes to compile)."""
    nbits, W = src.shape[0], src.shape[2]
    nw = W - 2
    kind, sa, se, ja, goff = work[q, 0], work[q, 2], work[q, 3], work[q, 4], work[q, 5]
    acc = acc and work[q, 6] != 0
    o0 = o1 = o2 = o3 = 0
    x0 = x1 = x2 = x3 = 0
    if stream:
        o0, o1, o2, o3 = offs[0, 0], offs[0, 1], offs[0, 2], offs[0, 3]
        x0, x1, x2, x3 = dxs[0, 0], dxs[0, 1], dxs[0, 2], dxs[0, 3]
    off = (o0, o1, o2, o3)
    if kind == 0 and collide and model == 1:
        g0, g1 = sa * W + 1, (se - 1) * W + nw + 1
        sh = (shifts(x0), shifts(x1), shifts(x2), shifts(x3))
        offw = (o0 * W, o1 * W, o2 * W, o3 * W)
        if nf > 0:
            bern_span(a2[0], g0, g1, goff, keys, FORCE_STREAM, fdig, nf)
            flat_sq(s2, d2, a2, g0, g1, offw, sh, nf)
        else:
            flat_sq(s2, d2, a2, g0, g1, offw, sh, 0)
        for s in range(sa, se):
            ghosts(dst, s)
            if acc:
                row_counts(src, dst, s, ja + s - sa, off, nbits, counts)
    word_rows = sa if kind == 0 and collide and model == 1 else se
    for s in range(sa, word_rows):
        j = ja + s - sa
        r0, r1, r2, r3 = s + o0, s + o1, s + o2, s + o3
        for w in range(1, nw + 1):
            wm, wp = w - 1, w + 1
            n0 = pull(src, 0, r0, w, wm, wp, x0)
            n1 = pull(src, 1, r1, w, wm, wp, x1)
            n2 = pull(src, 2, r2, w, wm, wp, x2)
            n3 = pull(src, 3, r3, w, wm, wp, x3)
            if collide:
                idx = np.uint64(s * W + w + goff)
                if model == 1:
                    p = (n0 & n2 & ~n1 & ~n3) | (n1 & n3 & ~n0 & ~n2)
                    c0, c1, c2, c3 = n0 ^ p, n1 ^ p, n2 ^ p, n3 ^ p
                else:
                    c0, c1, c2, c3 = n0, n1, n2, n3
                sw = solid[j, w - 1]
                fl = ~sw
                if sw != Z:
                    c0, c2 = (c0 & fl) | (n2 & sw), (c2 & fl) | (n0 & sw)
                    c1, c3 = (c1 & fl) | (n3 & sw), (c3 & fl) | (n1 & sw)
                if nf > 0:
                    m = c2 & ~c0 & fl & bern(idx, keys, FORCE_STREAM, fdig, nf)
                    c2, c0 = c2 ^ m, c0 ^ m
                if nwd > 0:
                    m = c2 & ~c0 & moving[j, w - 1] & bern(idx, keys, WALL_STREAM, wdig, nwd)
                    c2, c0 = c2 ^ m, c0 ^ m
                n0, n1, n2, n3 = c0, c1, c2, c3
            dst[0, s, w], dst[1, s, w], dst[2, s, w], dst[3, s, w] = n0, n1, n2, n3
        ghosts(dst, s)
        if acc and collide:
            row_counts(src, dst, s, j, off, nbits, counts)


def _sweep_sq(src, dst, t, stream, collide, model, chir, keys, solid, moving,
             fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, aux, work):
    """One sweep of the square lattice (see _sweep_tri; one block of rows): HPP's pair flip,
    bounce-back, forcing (2 -> 0) and the moving-wall drive."""
    nbits, ns, W = src.shape
    s2 = src.reshape(nbits, ns * W)
    d2 = dst.reshape(nbits, ns * W)
    a2 = aux.reshape(aux.shape[0], ns * W)
    for q in nb.prange(work.shape[0]):  # q: unsigned in a parfor, int64 in a loop: one signature
        item_sq(src, dst, s2, d2, a2, np.int64(q), t, stream, collide, model, chir, keys, solid, moving,
                fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, work)


@nb.njit(parallel=True, cache=True)
def copy_kernel(a, b):
    """STREAM copy b[:] = a[:]: reads and writes 8 bytes per element."""
    for i in nb.prange(a.shape[0]):
        b[i] = a[i]


def _renamed(f, name):
    """f under another name. numba's disk cache is keyed by a function's name, line and
    signature, not by its flags: a serial and a parallel build of ONE function object would
    share one entry and load each other's code."""
    g = types.FunctionType(f.__code__.replace(co_name=name, co_qualname=name), f.__globals__, name,
                           f.__defaults__, f.__closure__)
    g.__qualname__, g.__doc__ = name, f.__doc__
    return g


# one serial and one threaded build of each sweep, both calling the same compiled work-item
# function (prange is range in the serial build, which skips numba's parallel machinery)
sweep_tri = nb.njit(cache=True)(_sweep_tri)
sweep_sq = nb.njit(cache=True)(_sweep_sq)
sweep_tri_par = nb.njit(parallel=True, cache=True)(_renamed(_sweep_tri, "_sweep_tri_par"))
sweep_sq_par = nb.njit(parallel=True, cache=True)(_renamed(_sweep_sq, "_sweep_sq_par"))


@nb.njit(cache=True)
def step_keys(seed, t, keys):
    """keys[k] = (((seed 1000003 + t) 64 + k) 65537) mod 2^64, as rules.random_words."""
    base = np.uint64(seed) * np.uint64(1000003) + np.uint64(t)
    for k in range(keys.shape[0]):
        keys[k] = (base * np.uint64(64) + np.uint64(k)) * np.uint64(65537)


@nb.njit(cache=True)
def advance_tri(a, b, t0, n, seed, model, chir, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest, acc,
          counts, work):
    """n steps from pre-collision stored planes a (b: scratch; bits): collide at t0,
    then stream + collide for t0+1 .. t0+n-1, then stream. Returns (result, scratch): the two
    buffers, swapped or not. (sweep_tri)"""
    keys = np.empty(33, np.uint64)
    aux = np.empty((1, a.shape[1], a.shape[2]), np.uint64)  # forcing bits of the flat loops
    nblk = offs.shape[0]
    step_keys(seed, t0, keys)
    sweep_tri(a, b, t0, NO, YES, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, aux, work)
    ghost_rows(b, nblk)
    for t in range(t0 + 1, t0 + n):
        step_keys(seed, t, keys)
        sweep_tri(b, a, t, YES, YES, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, aux, work)
        ghost_rows(a, nblk)
        a, b = b, a
    sweep_tri(b, a, T0, YES, NO, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, aux, work)
    ghost_rows(a, nblk)
    return a, b


@nb.njit(cache=True)
def advance_tri_par(a, b, t0, n, seed, model, chir, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest, acc,
          counts, work):
    """n steps from pre-collision stored planes a (b: scratch; bits): collide at t0,
    then stream + collide for t0+1 .. t0+n-1, then stream. Returns (result, scratch): the two
    buffers, swapped or not. (sweep_tri_par)"""
    keys = np.empty(33, np.uint64)
    aux = np.empty((1, a.shape[1], a.shape[2]), np.uint64)  # forcing bits of the flat loops
    nblk = offs.shape[0]
    step_keys(seed, t0, keys)
    sweep_tri_par(a, b, t0, NO, YES, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, aux, work)
    ghost_rows(b, nblk)
    for t in range(t0 + 1, t0 + n):
        step_keys(seed, t, keys)
        sweep_tri_par(b, a, t, YES, YES, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, aux, work)
        ghost_rows(a, nblk)
        a, b = b, a
    sweep_tri_par(b, a, T0, YES, NO, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, aux, work)
    ghost_rows(a, nblk)
    return a, b


@nb.njit(cache=True)
def advance_sq(a, b, t0, n, seed, model, chir, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest, acc,
          counts, work):
    """n steps from pre-collision stored planes a (b: scratch; bits): collide at t0,
    then stream + collide for t0+1 .. t0+n-1, then stream. Returns (result, scratch): the two
    buffers, swapped or not. (sweep_sq)"""
    keys = np.empty(33, np.uint64)
    aux = np.empty((1, a.shape[1], a.shape[2]), np.uint64)  # forcing bits of the flat loops
    nblk = offs.shape[0]
    step_keys(seed, t0, keys)
    sweep_sq(a, b, t0, NO, YES, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, aux, work)
    ghost_rows(b, nblk)
    for t in range(t0 + 1, t0 + n):
        step_keys(seed, t, keys)
        sweep_sq(b, a, t, YES, YES, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, aux, work)
        ghost_rows(a, nblk)
        a, b = b, a
    sweep_sq(b, a, T0, YES, NO, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, aux, work)
    ghost_rows(a, nblk)
    return a, b


@nb.njit(cache=True)
def advance_sq_par(a, b, t0, n, seed, model, chir, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest, acc,
          counts, work):
    """n steps from pre-collision stored planes a (b: scratch; bits): collide at t0,
    then stream + collide for t0+1 .. t0+n-1, then stream. Returns (result, scratch): the two
    buffers, swapped or not. (sweep_sq_par)"""
    keys = np.empty(33, np.uint64)
    aux = np.empty((1, a.shape[1], a.shape[2]), np.uint64)  # forcing bits of the flat loops
    nblk = offs.shape[0]
    step_keys(seed, t0, keys)
    sweep_sq_par(a, b, t0, NO, YES, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, aux, work)
    ghost_rows(b, nblk)
    for t in range(t0 + 1, t0 + n):
        step_keys(seed, t, keys)
        sweep_sq_par(b, a, t, YES, YES, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, aux, work)
        ghost_rows(a, nblk)
        a, b = b, a
    sweep_sq_par(b, a, T0, YES, NO, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, aux, work)
    ghost_rows(a, nblk)
    return a, b


# --- temporal blocking: several sweeps per pass over a tile of rows ------------------------------
# Out of cache a sweep streams the lattice from memory and back. A pass instead copies a band of
# block-rows and a halo of m rows each side into cache-sized local planes (the stored layout of
# bits with H = the band + 2 m), runs m sweeps there, the valid rows shrinking by one a side a
# sweep, and writes the band back: memory traffic of one sweep for m (Wellein et al. 2009,
# Nguyen et al. 2010). The work items are the plain ones with the counter offset of the random
# streams (global minus local flat position) and a flag for the band's own rows (the only ones
# counted), so every site draws the same bits and the states are identical to the plain sweeps.

@nb.njit(cache=True)
def tile_items(items, nblk, L, lo, hi, i0, H, W, special, o0, o1):
    """Work items (see _sweep_tri, 7 columns) of local block-rows lo <= l < hi of every block of a
    tile of L block-rows a block, local row l holding block-row (i0 + l) mod H: runs of one kind,
    cut where the rows wrap and at the band's own rows o0 <= l < o1 (the counted ones). Returns
    their number."""
    n = 0
    for b in range(nblk):
        l = lo
        while l < hi:
            i = (i0 + l) % H
            kind = special[nblk * i + b]
            own = o0 <= l < o1
            e = l + 1
            while e < hi:
                ie = (i0 + e) % H
                if ie == 0 or special[nblk * ie + b] != kind or (o0 <= e < o1) != own:
                    break
                e += 1
            sl, sg = b * (L + 2) + 1 + l, b * (H + 2) + 1 + i
            items[n, 0], items[n, 1], items[n, 2], items[n, 3] = kind, b, sl, sl + e - l
            items[n, 4], items[n, 5], items[n, 6] = nblk * i + b, (sg - sl) * W, 1 if own else 0
            n += 1
            l = e
    return n


@nb.njit(inline="always", cache=True)
def copy_row(src, i, dst, j):
    """Stored row i of every plane of src to row j of dst (ghost words included)."""
    for k in range(src.shape[0]):
        for w in range(src.shape[2]):
            dst[k, j, w] = src[k, i, w]


@nb.njit(cache=True)
def tile(a, b, x, y, aux, items, i0, own, depth, m, flags, keys, tri, model, chir, solid, moving, fdig,
         nf, wdig, nwd, dxs, offs, rest, acc, counts, special):
    """m <= depth sweeps (flags[s] = (stream, collide, t)) of block-rows i0 <= i < i0 + own of
    every block, from stored planes a into b, through local planes x, y (nbits, nblk (L + 2), W):
    local row l of a block holds block-row (i0 - depth + l) mod H, L = x.shape[1] / nblk - 2 (the
    band and depth rows a side; offs, dxs: pull_layout of these local planes); sweep s computes
    rows s < l < L - s - 1, whose sources are still valid."""
    nbits, ns, W = a.shape
    nblk = offs.shape[0]
    H = (ns - 2 * nblk) // nblk
    L = x.shape[1] // nblk - 2
    for bb in range(nblk):  # explicit loops: a slice assignment may copy through a temporary
        for l in range(L):
            copy_row(a, bb * (H + 2) + 1 + (i0 - depth + l + H) % H, x, bb * (L + 2) + 1 + l)
    n2 = x.shape[1] * W
    for s in range(m):
        n = tile_items(items, nblk, L, s + 1, L - s - 1, i0 - depth + H, H, W, special, depth, depth + own)
        x2, y2, a2 = x.reshape(nbits, n2), y.reshape(nbits, n2), aux.reshape(1, n2)
        stream, collide, t = flags[s, 0] != 0, flags[s, 1] != 0, flags[s, 2]
        for q in range(n):
            if tri:
                item_tri(x, y, x2, y2, a2, np.int64(q), t, stream, collide, model, chir, keys[s], solid, moving,
                         fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, items)
            else:
                item_sq(x, y, x2, y2, a2, np.int64(q), t, stream, collide, model, chir, keys[s], solid, moving,
                        fdig, nf, wdig, nwd, dxs, offs, rest, acc, counts, items)
        x, y = y, x
    for bb in range(nblk):
        for l in range(depth, depth + own):
            copy_row(x, bb * (L + 2) + 1 + l, b, bb * (H + 2) + 1 + (i0 - depth + l) % H)


def _passes(a, b, t0, n, seed, tri, model, chir, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest, acc,
            counts, special, band, depth, parts):
    """advance_tri/advance_sq with temporal blocking: the same n + 1 sweeps (collide at t0, then
    stream + collide, then stream) in passes of up to `depth` sweeps over tiles of `band`
    block-rows, `parts` shares of the tiles (one a thread) with their own local planes.
    offs, dxs: pull_layout of a tile's local planes. Returns (result, scratch)."""
    nbits, ns, W = a.shape
    nblk = offs.shape[0]
    H = (ns - 2 * nblk) // nblk
    ntiles = (H + band - 1) // band
    sweeps = n + 1
    flags = np.zeros((sweeps, 3), np.int64)
    keys = np.zeros((sweeps, 33), np.uint64)
    for s in range(sweeps):
        flags[s, 0], flags[s, 1] = 1 if s > 0 else 0, 1 if s < n else 0
        flags[s, 2] = t0 + s if s < n else 0
        step_keys(seed, t0 + min(s, n - 1), keys[s])
    L = band + 2 * depth
    x = np.zeros((parts, nbits, nblk * (L + 2), W), np.uint64)
    y = np.zeros_like(x)
    aux = np.zeros((parts, 1, nblk * (L + 2), W), np.uint64)
    items = np.zeros((parts, nblk * (L + 2), 7), np.int64)
    s0 = 0
    while s0 < sweeps:
        m = min(depth, sweeps - s0)
        for p in nb.prange(parts):
            for k in range(p, ntiles, parts):
                i0 = k * band
                tile(a, b, x[p], y[p], aux[p], items[p], i0, min(band, H - i0), depth, m, flags[s0:s0 + m],
                     keys[s0:s0 + m], tri, model, chir, solid, moving, fdig, nf, wdig, nwd, dxs, offs, rest,
                     acc, counts, special)
        ghost_rows(b, nblk)
        a, b = b, a
        s0 += m
    return a, b


advance_blocked = nb.njit(cache=True)(_passes)
advance_blocked_par = nb.njit(parallel=True, cache=True)(_renamed(_passes, "_passes_par"))
