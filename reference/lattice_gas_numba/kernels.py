"""numba kernels of the bit-sliced lattice gas (see reference.lattice_gas_bits for the
algebra). Module-level so that numba caches the compiled code on disk (cache=True); this
package's __init__ does not import it, so only a bit-sliced run pays for numba.
"""
import llvmlite.binding as llvm
import numpy as np
import numba as nb

# The bulk word loop reads 6-7 rows of one array and writes 6-7 rows of another: LLVM can only
# vectorise it behind run-time overlap checks (about 50 pointer pairs), more than its default
# limit of 8 allows. Raise the limits (process-wide LLVM options; they decide only whether a
# checked vector version of a loop is emitted, never what any loop computes).
for _opt in ("-runtime-memory-check-threshold=256", "-vectorize-memory-check-threshold=256",
             "-memory-check-merge-threshold=256"):
    llvm.set_option("", _opt)

C1, C2, C3 = np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB), np.uint64(0x9E3779B97F4A7C15)
CI = np.uint64(0xD1B54A32D192ED03)
ONE, Z = np.uint64(1), np.uint64(0)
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

@nb.njit(inline="always", cache=True)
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

@nb.njit(inline="always", cache=True)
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


@nb.njit(inline="always", cache=True)
def pull_bf(a, w, wm, wp, sl, sr, ml, mu):
    return ((a[w] << sl) >> sr) | ((a[wm] >> S63) & ml) | ((a[wp] << S63) & mu)


@nb.njit(inline="always", cache=True)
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


@nb.njit(inline="always", cache=True)
def bern_row(out, base, keys, s0, digits, ndig):
    """out[w] = bern(base + w, keys, s0, digits, ndig) for every w, the digit loop outside
    (same AND/OR ladder, same words)."""
    nw = out.shape[0]
    fill = ALL if ndig > 0 and digits[0] == 2 else Z
    for w in range(nw):
        out[w] = fill
    if ndig == 0 or digits[0] == 2:
        return
    for k in range(ndig - 1, -1, -1):
        key, one = keys[s0 + k], digits[k] == 1
        for w in range(nw):
            r = mix(np.uint64(base + w) * CI + key)
            out[w] = (r | out[w]) if one else (r & out[w])


@nb.njit(inline="always", cache=True)
def span_tri(lo, hi, src, dst, aux, r0, r1, r2, r3, r4, r5, j, sh, model, chir, ralt, key, base,
             rest, nf):
    """Bulk words 1 <= lo <= w < hi <= nw - 1 of row j (no solid or moving site in it): pull
    links k from rows r_k of src, collide, force (words aux[0, j]), store into row j of dst (the
    rest link into aux[0, ny] when there is none: a row the loop never aliases); returns the 14
    link counts before / after the collision. Whole arrays and indices, no row views (a view
    costs two atomic reference-count updates)."""
    ny = src.shape[1]
    o6, j6 = (dst, j) if rest else (aux, ny)
    k6 = 6 if rest else 0
    sl0, sr0, ml0, mu0 = sh[0]
    sl1, sr1, ml1, mu1 = sh[1]
    sl2, sr2, ml2, mu2 = sh[2]
    sl3, sr3, ml3, mu3 = sh[3]
    sl4, sr4, ml4, mu4 = sh[4]
    sl5, sr5, ml5, mu5 = sh[5]
    p0 = p1 = p2 = p3 = p4 = p5 = p6 = 0
    q0 = q1 = q2 = q3 = q4 = q5 = q6 = 0
    for w in range(lo, hi):
        wm, wp = w - 1, w + 1
        n0 = ((src[0, r0, w] << sl0) >> sr0) | ((src[0, r0, wm] >> S63) & ml0) | ((src[0, r0, wp] << S63) & mu0)
        n1 = ((src[1, r1, w] << sl1) >> sr1) | ((src[1, r1, wm] >> S63) & ml1) | ((src[1, r1, wp] << S63) & mu1)
        n2 = ((src[2, r2, w] << sl2) >> sr2) | ((src[2, r2, wm] >> S63) & ml2) | ((src[2, r2, wp] << S63) & mu2)
        n3 = ((src[3, r3, w] << sl3) >> sr3) | ((src[3, r3, wm] >> S63) & ml3) | ((src[3, r3, wp] << S63) & mu3)
        n4 = ((src[4, r4, w] << sl4) >> sr4) | ((src[4, r4, wm] >> S63) & ml4) | ((src[4, r4, wp] << S63) & mu4)
        n5 = ((src[5, r5, w] << sl5) >> sr5) | ((src[5, r5, wm] >> S63) & ml5) | ((src[5, r5, wp] << S63) & mu5)
        n6 = src[k6, j, w] if rest else Z
        p0 += popc(n0)
        p1 += popc(n1)
        p2 += popc(n2)
        p3 += popc(n3)
        p4 += popc(n4)
        p5 += popc(n5)
        p6 += popc(n6)
        r = mix(np.uint64(base + w) * CI + key) if chir == 0 else ralt
        c0, c1, c2, c3, c4, c5, c6 = fhp_tri(n0, n1, n2, n3, n4, n5, n6, r, model)
        if nf > 0:
            m = c3 & ~c0 & aux[0, j, w]
            c3, c0 = c3 ^ m, c0 ^ m
        q0 += popc(c0)
        q1 += popc(c1)
        q2 += popc(c2)
        q3 += popc(c3)
        q4 += popc(c4)
        q5 += popc(c5)
        q6 += popc(c6)
        dst[0, j, w], dst[1, j, w], dst[2, j, w] = c0, c1, c2
        dst[3, j, w], dst[4, j, w], dst[5, j, w] = c3, c4, c5
        if rest:
            o6[k6, j6, w] = c6
    return p0, p1, p2, p3, p4, p5, p6, q0, q1, q2, q3, q4, q5, q6


# rows shorter than this stay in the generic loop: the vector loop's set-up (run-time overlap
# checks) costs more than it saves on short rows (measured: 1024 sites, 16 words a row, slower)
BULK_MIN_WORDS = 32


def _sweep_tri(src, dst, t, stream, collide, model, chir, keys, solid, moving,
              fdig, nf, wdig, nwd, dx, dy, rest, acc, counts, frow):
    ny, nw = src.shape[1], src.shape[2]
    for j in nb.prange(ny):
        # source row and column shift of every link, once per row (no divisions per word)
        r0, r1, r2, r3, r4, r5 = j, j, j, j, j, j
        s0, s1, s2, s3, s4, s5 = 0, 0, 0, 0, 0, 0
        if stream:
            r0, r1, r2 = (j - dy[0]) % ny, (j - dy[1]) % ny, (j - dy[2]) % ny
            r3, r4, r5 = (j - dy[3]) % ny, (j - dy[4]) % ny, (j - dy[5]) % ny
            s0, s1, s2 = dx[r0 & 1, 0], dx[r1 & 1, 1], dx[r2 & 1, 2]
            s3, s4, s5 = dx[r3 & 1, 3], dx[r4 & 1, 4], dx[r5 & 1, 5]
        # a row without solid or moving sites: every word but the two edge words in the
        # vectorised bulk loop, the edge words (wrap-around neighbours) in the generic loop
        special = nw < BULK_MIN_WORDS
        for w in range(nw if not special else 0):
            if solid[j, w] != Z or (nwd > 0 and moving[j, w] != Z):
                special = True
        wstep = 1
        if collide and not special and nw >= BULK_MIN_WORDS:
            wstep = nw - 1
            sh = (shifts(s0), shifts(s1), shifts(s2), shifts(s3), shifts(s4), shifts(s5))
            ralt = ODD if (j + t) % 2 == 0 else ~ODD
            if nf > 0:
                bern_row(frow[0, j], j * nw, keys, 1, fdig, nf)
            if model == 2 and not rest and nf == 0:  # FHP-I in the bulk: flags as constants
                cnt = span_tri(1, nw - 1, src, dst, frow, r0, r1, r2, r3, r4, r5, j, sh, 2, chir,
                               ralt, keys[0], j * nw, False, 0)
            else:
                cnt = span_tri(1, nw - 1, src, dst, frow, r0, r1, r2, r3, r4, r5, j, sh, model, chir,
                               ralt, keys[0], j * nw, rest, nf)
            if acc:
                for k in range(6):
                    counts[0, k, j] += cnt[k]
                    counts[1, k, j] += cnt[7 + k]
                if rest:
                    counts[0, 6, j] += cnt[6]
                    counts[1, 6, j] += cnt[13]
        for w in range(nw):
            if wstep > 1 and 0 < w < nw - 1:
                continue  # done in the bulk loop
            wm = w - 1 if w > 0 else nw - 1
            wp = w + 1 if w < nw - 1 else 0
            n0 = pull(src, 0, r0, w, wm, wp, s0)
            n1 = pull(src, 1, r1, w, wm, wp, s1)
            n2 = pull(src, 2, r2, w, wm, wp, s2)
            n3 = pull(src, 3, r3, w, wm, wp, s3)
            n4 = pull(src, 4, r4, w, wm, wp, s4)
            n5 = pull(src, 5, r5, w, wm, wp, s5)
            n6 = src[6, j, w] if rest else Z
            if collide:
                idx = np.uint64(j * nw + w)
                if acc:
                    counts[0, 0, j] += popc(n0)
                    counts[0, 1, j] += popc(n1)
                    counts[0, 2, j] += popc(n2)
                    counts[0, 3, j] += popc(n3)
                    counts[0, 4, j] += popc(n4)
                    counts[0, 5, j] += popc(n5)
                    if rest:
                        counts[0, 6, j] += popc(n6)
                if model >= 2:
                    if chir == 0:
                        r = mix(idx * CI + keys[0])
                    elif (j + t) % 2 == 0:
                        r = ODD
                    else:
                        r = ~ODD
                    e0, e1, e2, e3, e4, e5 = ~n0, ~n1, ~n2, ~n3, ~n4, ~n5
                    # axis a holds a head-on pair (a_a), one particle (x_a) or any (o_a)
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
                else:
                    c0, c1, c2, c3, c4, c5, c6 = n0, n1, n2, n3, n4, n5, n6
                sw = solid[j, w]
                fl = ~sw
                if sw != Z:
                    c0, c3 = (c0 & fl) | (n3 & sw), (c3 & fl) | (n0 & sw)
                    c1, c4 = (c1 & fl) | (n4 & sw), (c4 & fl) | (n1 & sw)
                    c2, c5 = (c2 & fl) | (n5 & sw), (c5 & fl) | (n2 & sw)
                    c6 = (c6 & fl) | (n6 & sw)
                if nf > 0:
                    m = c3 & ~c0 & fl & bern(idx, keys, 1, fdig, nf)
                    c3, c0 = c3 ^ m, c0 ^ m
                if nwd > 0:
                    mv = moving[j, w] & bern(idx, keys, 17, wdig, nwd)
                    m = c2 & ~c1 & mv
                    c2, c1 = c2 ^ m, c1 ^ m
                    m = c4 & ~c5 & mv
                    c4, c5 = c4 ^ m, c5 ^ m
                n0, n1, n2, n3, n4, n5, n6 = c0, c1, c2, c3, c4, c5, c6
                if acc:
                    counts[1, 0, j] += popc(n0)
                    counts[1, 1, j] += popc(n1)
                    counts[1, 2, j] += popc(n2)
                    counts[1, 3, j] += popc(n3)
                    counts[1, 4, j] += popc(n4)
                    counts[1, 5, j] += popc(n5)
                    if rest:
                        counts[1, 6, j] += popc(n6)
            dst[0, j, w], dst[1, j, w], dst[2, j, w] = n0, n1, n2
            dst[3, j, w], dst[4, j, w], dst[5, j, w] = n3, n4, n5
            if rest:
                dst[6, j, w] = n6

def _sweep_sq(src, dst, t, stream, collide, model, chir, keys, solid, moving,
             fdig, nf, wdig, nwd, dx, dy, rest, acc, counts):
    ny, nw = src.shape[1], src.shape[2]
    for j in nb.prange(ny):
        r0, r1, r2, r3 = j, j, j, j
        s0, s1, s2, s3 = 0, 0, 0, 0
        if stream:
            r0, r1, r2, r3 = (j - dy[0]) % ny, (j - dy[1]) % ny, (j - dy[2]) % ny, (j - dy[3]) % ny
            s0, s1, s2, s3 = dx[0, 0], dx[0, 1], dx[0, 2], dx[0, 3]
        for w in range(nw):
            wm = w - 1 if w > 0 else nw - 1
            wp = w + 1 if w < nw - 1 else 0
            n0 = pull(src, 0, r0, w, wm, wp, s0)
            n1 = pull(src, 1, r1, w, wm, wp, s1)
            n2 = pull(src, 2, r2, w, wm, wp, s2)
            n3 = pull(src, 3, r3, w, wm, wp, s3)
            if collide:
                idx = np.uint64(j * nw + w)
                if acc:
                    counts[0, 0, j] += popc(n0)
                    counts[0, 1, j] += popc(n1)
                    counts[0, 2, j] += popc(n2)
                    counts[0, 3, j] += popc(n3)
                if model == 1:
                    p = (n0 & n2 & ~n1 & ~n3) | (n1 & n3 & ~n0 & ~n2)
                    c0, c1, c2, c3 = n0 ^ p, n1 ^ p, n2 ^ p, n3 ^ p
                else:
                    c0, c1, c2, c3 = n0, n1, n2, n3
                sw = solid[j, w]
                fl = ~sw
                if sw != Z:
                    c0, c2 = (c0 & fl) | (n2 & sw), (c2 & fl) | (n0 & sw)
                    c1, c3 = (c1 & fl) | (n3 & sw), (c3 & fl) | (n1 & sw)
                if nf > 0:
                    m = c2 & ~c0 & fl & bern(idx, keys, 1, fdig, nf)
                    c2, c0 = c2 ^ m, c0 ^ m
                if nwd > 0:
                    m = c2 & ~c0 & moving[j, w] & bern(idx, keys, 17, wdig, nwd)
                    c2, c0 = c2 ^ m, c0 ^ m
                n0, n1, n2, n3 = c0, c1, c2, c3
                if acc:
                    counts[1, 0, j] += popc(n0)
                    counts[1, 1, j] += popc(n1)
                    counts[1, 2, j] += popc(n2)
                    counts[1, 3, j] += popc(n3)
            dst[0, j, w], dst[1, j, w], dst[2, j, w], dst[3, j, w] = n0, n1, n2, n3

@nb.njit(parallel=True, cache=True)
def copy_kernel(a, b):
    """STREAM copy b[:] = a[:]: reads and writes 8 bytes per element."""
    for i in nb.prange(a.shape[0]):
        b[i] = a[i]



# one serial and one threaded build of each sweep (a serial build compiles faster; prange is
# range there)
sweep_tri = nb.njit(cache=True)(_sweep_tri)
sweep_sq = nb.njit(cache=True)(_sweep_sq)
sweep_tri_par = nb.njit(parallel=True, cache=True)(_sweep_tri)
sweep_sq_par = nb.njit(parallel=True, cache=True)(_sweep_sq)


@nb.njit(cache=True)
def step_keys(seed, t, keys):
    """keys[k] = (((seed 1000003 + t) 64 + k) 65537) mod 2^64, as lattice_gas_rules.random_words."""
    base = np.uint64(seed) * np.uint64(1000003) + np.uint64(t)
    for k in range(keys.shape[0]):
        keys[k] = (base * np.uint64(64) + np.uint64(k)) * np.uint64(65537)


@nb.njit(cache=True)
def advance_tri(a, b, t0, n, seed, model, chir, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest,
                acc, counts):
    """n steps from pre-collision planes a (b: scratch): collide at t0, then stream + collide
    for t0+1 .. t0+n-1, then stream. Returns (result, scratch): the two buffers, swapped or not."""
    keys = np.empty(33, np.uint64)
    frow = np.empty((1, a.shape[1] + 1, a.shape[2]), np.uint64)  # forcing words, spare row
    step_keys(seed, t0, keys)
    sweep_tri(a, b, t0, False, True, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts, frow)
    for t in range(t0 + 1, t0 + n):
        step_keys(seed, t, keys)
        sweep_tri(b, a, t, True, True, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts, frow)
        a, b = b, a
    sweep_tri(b, a, 0, True, False, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts, frow)
    return a, b


@nb.njit(cache=True)
def advance_tri_par(a, b, t0, n, seed, model, chir, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts):
    """n steps from pre-collision planes a (b: scratch): collide at t0, then stream + collide
    for t0+1 .. t0+n-1, then stream. Returns (result, scratch): the two buffers, swapped or not."""
    keys = np.empty(33, np.uint64)
    frow = np.empty((1, a.shape[1] + 1, a.shape[2]), np.uint64)  # forcing words, spare row
    step_keys(seed, t0, keys)
    sweep_tri_par(a, b, t0, False, True, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts, frow)
    for t in range(t0 + 1, t0 + n):
        step_keys(seed, t, keys)
        sweep_tri_par(b, a, t, True, True, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts, frow)
        a, b = b, a
    sweep_tri_par(b, a, 0, True, False, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts, frow)
    return a, b


@nb.njit(cache=True)
def advance_sq(a, b, t0, n, seed, model, chir, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts):
    """n steps from pre-collision planes a (b: scratch): collide at t0, then stream + collide
    for t0+1 .. t0+n-1, then stream. Returns (result, scratch): the two buffers, swapped or not."""
    keys = np.empty(33, np.uint64)
    step_keys(seed, t0, keys)
    sweep_sq(a, b, t0, False, True, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts)
    for t in range(t0 + 1, t0 + n):
        step_keys(seed, t, keys)
        sweep_sq(b, a, t, True, True, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts)
        a, b = b, a
    sweep_sq(b, a, 0, True, False, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts)
    return a, b


@nb.njit(cache=True)
def advance_sq_par(a, b, t0, n, seed, model, chir, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts):
    """n steps from pre-collision planes a (b: scratch): collide at t0, then stream + collide
    for t0+1 .. t0+n-1, then stream. Returns (result, scratch): the two buffers, swapped or not."""
    keys = np.empty(33, np.uint64)
    step_keys(seed, t0, keys)
    sweep_sq_par(a, b, t0, False, True, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts)
    for t in range(t0 + 1, t0 + n):
        step_keys(seed, t, keys)
        sweep_sq_par(b, a, t, True, True, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts)
        a, b = b, a
    sweep_sq_par(b, a, 0, True, False, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts)
    return a, b
