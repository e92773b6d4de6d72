"""numba kernels of the bit-sliced lattice gas (see reference.lattice_gas_bits for the
algebra). Module-level so that numba caches the compiled code on disk (cache=True); this
package's __init__ does not import it, so only a bit-sliced run pays for numba.
"""
import numpy as np
import numba as nb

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


def _sweep_tri(src, dst, t, stream, collide, model, chir, keys, solid, moving,
              fdig, nf, wdig, nwd, dx, dy, rest, acc, counts):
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
        for w in range(nw):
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
    step_keys(seed, t0, keys)
    sweep_tri(a, b, t0, False, True, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts)
    for t in range(t0 + 1, t0 + n):
        step_keys(seed, t, keys)
        sweep_tri(b, a, t, True, True, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts)
        a, b = b, a
    sweep_tri(b, a, 0, True, False, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts)
    return a, b


@nb.njit(cache=True)
def advance_tri_par(a, b, t0, n, seed, model, chir, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts):
    """n steps from pre-collision planes a (b: scratch): collide at t0, then stream + collide
    for t0+1 .. t0+n-1, then stream. Returns (result, scratch): the two buffers, swapped or not."""
    keys = np.empty(33, np.uint64)
    step_keys(seed, t0, keys)
    sweep_tri_par(a, b, t0, False, True, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts)
    for t in range(t0 + 1, t0 + n):
        step_keys(seed, t, keys)
        sweep_tri_par(b, a, t, True, True, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts)
        a, b = b, a
    sweep_tri_par(b, a, 0, True, False, model, chir, keys, solid, moving, fdig, nf, wdig, nwd, dx, dy, rest, acc, counts)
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
