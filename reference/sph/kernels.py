"""Compiled SPH pair loops (numba): the fast path of partival.reference.sph.

The pair list: the particles are binned by the chapter's counting sort (section 10.2.5,
partival.reference.neighbors.Bins: bin side >= the listed cutoff); `build_pairs` walks each bin and
the forward half of its 3 x 3 neighbourhood once and keeps the partner t of every pair
(s, t), s < t, closer than the support plus a skin (without a skin it sums the declared
density on the way; with one, `density_loop` does each step) (CSR rows `offs`,
int32: 4 bytes a pair, so the list of 1e5 pairs stays in the core's cache); the wall and
force loops run over that list and recompute x_s - x_t, W and dW/dr from the positions, each
term's arithmetic the same as its numpy statement in reference/sph/terms.py (equal to
round-off: tests/test_sph_fast.py). s, t are positions in bin order: the engine gathers x,
v, m, rho, p in that order and scatters the sums back (reference/sph/fast.py).

Model codes: the terms in terms.py name theirs (`fast=` in each factory); a model without one
has no compiled loop and needs time.implementation = "numpy".
"""
from __future__ import annotations

import functools

import numpy as np
from ..lazyjit import lazy_njit, ready

# smoothing kernels f(q) (reference/sph/smoothing.py), by code
KERNEL_CODE = {"cubic_spline": 0, "wendland_c2": 1, "lucy": 2, "poly6": 3, "spiky": 4, "viscosity": 5,
               "wendland_c4": 6}
# pressure, viscosity, wall-force codes (0 = not declared)
P_SYMMETRIC, P_CHAPTER, P_ADAMI = 1, 2, 3
V_MORRIS, V_LAPLACIAN, V_ARTIFICIAL = 1, 2, 3
# slots of the parameter vector of `forces`
PRM = ("h", "c0", "alpha", "nu", "rho0", "lap_code", "lap_scale", "lap_H", "eps", "tn", "w_dx",
       "D", "r0", "p1", "p2", "pb", "sigma", "cut")
SLOT = {k: i for i, k in enumerate(PRM)}
# LLVM flags of the force loop: reassociation (the sums and the pair coefficient may be
# reordered), fused multiply-add, reciprocals, the sign of zero; not nnan/ninf, so a diverging
# state still gives inf/NaN. 20-25 % off the loop at 1e5 particles (CPU time, A/B in one
# process, docs/sph.md); the results move at round-off (1e-15 relative), within the 1e-11 of
# tests/test_sph_fast.py. The density and walk loops gained nothing from them and stay exact.
FORCE_FASTMATH = frozenset({"reassoc", "contract", "arcp", "nsz"})


@lazy_njit(cache=True, inline="always", error_model="numpy")
def _f(code, q):
    """Kernel shapes f(q), written without branches on q (the cubic spline's q < 1 test is
    unpredictable over a pair list): 0.25 (2-q)+^3 - (1-q)+^3 is the piecewise cubic."""
    if code == 0:
        a, b = max(2.0 - q, 0.0), max(1.0 - q, 0.0)
        return 0.25 * a * a * a - b * b * b
    if code == 1:
        s = max(1.0 - 0.5 * q, 0.0)
        return s ** 4 * (2.0 * q + 1.0)
    if code == 2:
        b = max(1.0 - q, 0.0)
        return (1.0 + 3.0 * q) * b * b * b
    if code == 3:
        return max(1.0 - q * q, 0.0) ** 3
    if code == 6:
        s = max(1.0 - 0.5 * q, 0.0)
        return s ** 6 * (35.0 / 12.0 * q * q + 3.0 * q + 1.0)
    return max(1.0 - q, 0.0) ** 3


@lazy_njit(cache=True, inline="always", error_model="numpy")
def _df(code, q):
    if code == 0:
        a, b = max(2.0 - q, 0.0), max(1.0 - q, 0.0)
        return -0.75 * a * a + 3.0 * b * b
    if code == 1:
        s = max(1.0 - 0.5 * q, 0.0)
        return -5.0 * q * s ** 3
    if code == 2:
        b = max(1.0 - q, 0.0)
        return -12.0 * q * b * b
    if code == 3:
        return -6.0 * q * max(1.0 - q * q, 0.0) ** 2
    if code == 6:
        s = max(1.0 - 0.5 * q, 0.0)
        return -7.0 / 3.0 * q * s ** 5 * (5.0 * q + 2.0)
    return -3.0 * max(1.0 - q, 0.0) ** 2


@lazy_njit(cache=True, inline="always", error_model="numpy")
def _ddf(code, q):
    if code == 0:
        return 1.5 * max(2.0 - q, 0.0) - 6.0 * max(1.0 - q, 0.0)
    if code == 1:
        s = max(1.0 - 0.5 * q, 0.0)
        return s * s * (10.0 * q - 5.0)
    if code == 2:
        return max(1.0 - q, 0.0) * (36.0 * q - 12.0)
    if code == 3:
        s = max(1.0 - q * q, 0.0)
        return -6.0 * s * s + 24.0 * q * q * s
    if code == 6:
        s = max(1.0 - 0.5 * q, 0.0)
        return 7.0 / 6.0 * s ** 4 * (35.0 * q * q - 8.0 * q - 4.0)
    return 6.0 * max(1.0 - q, 0.0)


@lazy_njit(cache=True, inline="always", error_model="numpy")
def _lap(code, scale, H, r):
    """lap W (2D) of kernel `code` with smoothing length H: Mueller's closed form (code 5) or
    f'' + f'/q (scale = sigma_2; for code 5 scale = its Laplacian constant 40/pi)."""
    q = r / H
    if code == 5:
        return scale / H ** 4 * max(1.0 - q, 0.0)
    radial = _df(code, q) / q if q > 0 else _ddf(code, q)
    return scale / H ** 4 * (_ddf(code, q) + radial)


@lazy_njit(cache=True, error_model="numpy")
def tait(rho, rho0, B, gamma, gamma_int, pb, out):
    """out = B ((rho/rho0)^gamma - 1) + pb (the Tait EOS of terms.py); an integral gamma
    (gamma_int >= 0) is raised by repeated multiplication."""
    for i in range(rho.shape[0]):
        x = rho[i] / rho0
        if gamma_int >= 0:
            y = 1.0
            for _ in range(gamma_int):
                y *= x
        else:
            y = x ** gamma
        out[i] = B * (y - 1.0) + pb


@lazy_njit(cache=True, error_model="numpy")
def take(order, a):
    """a[order] for a (N,) or (N, k) array (numpy's row gather of (N, 2) is ~10x slower)."""
    out = np.empty_like(a)
    for s in range(order.shape[0]):
        out[s] = a[order[s]]
    return out


@lazy_njit(cache=True, error_model="numpy")
def gather_walk(order, x, vv, m, fl):
    """x, vv (N, 2), m, fl (N,) in bin order, one pass (the inputs of build_pairs)."""
    n = order.shape[0]
    xs, vs, ms, fs = np.empty((n, 2)), np.empty((n, 2)), np.empty(n), np.empty(n, np.bool_)
    for s in range(n):
        i = order[s]
        xs[s, 0], xs[s, 1], vs[s, 0], vs[s, 1] = x[i, 0], x[i, 1], vv[i, 0], vv[i, 1]
        ms[s], fs[s] = m[i], fl[i]
    return xs, vs, ms, fs


@lazy_njit(cache=True, error_model="numpy")
def put(order, a):
    """The inverse of take: out[order] = a."""
    out = np.empty_like(a)
    for s in range(order.shape[0]):
        out[order[s]] = a[s]
    return out


@lazy_njit(cache=True, inline="always", error_model="numpy")
def _axis(c, a, n, periodic):
    """Bin coordinate c + a on an axis of n bins, or -1: open axes end; a periodic axis of two
    bins does not wrap (its other bin is reached without wrapping, from one side only)."""
    d = c + a
    if 0 <= d < n:
        return d
    if periodic and n > 2:
        return d % n
    return -1


@lazy_njit(cache=True, inline="always", error_model="numpy")
def _forward(c0, c1, shape, periodic, start, blo, bhi):
    """The bin (c0, c1) and the forward half of its 3 x 3 neighbourhood, (0,1), (1,-1), (1,0),
    (1,1): every pair of adjacent bins once. Fills the particle ranges [blo, bhi) of those
    bins (the bin itself first); returns their count. Empty bins are left out (an empty bin
    shares its start with the next one: a test on the starts alone once dropped that one)."""
    m = 0
    for k in range(5):
        a = 0 if k < 2 else 1
        b = 0 if k == 0 else (1 if k == 1 else k - 3)
        d0 = _axis(c0, a, shape[0], periodic[0])
        d1 = _axis(c1, b, shape[1], periodic[1])
        if d0 < 0 or d1 < 0:
            continue
        lin = d0 * shape[1] + d1
        if k == 0 or start[lin] < start[lin + 1]:  # the bin itself stays first (q == 0: t > s)
            blo[m], bhi[m] = start[lin], start[lin + 1]
            m += 1
    return m


@lazy_njit(cache=True, inline="always", error_model="numpy")
def _image(d, per, L):
    """The minimum image of a displacement d on an axis of period L (per) or d itself."""
    return d - L * np.round(d / L) if per else d


@lazy_njit(cache=True, error_model="numpy")
def delta_loop(offs, pt, xs, fl, ms, rhos, periodic, length, kcode, sigma, h, rcut, coef, out):
    """delta-SPH's density diffusion over the kept pair list, 2D or 3D (xs (N, d), bin order):
    out_s += coef sum_t (m_t / rho_t) (rho_t - rho_s) (-2 dW/dr / r) over the fluid-fluid pairs
    within rcut, and the mirror term at t (terms.delta_diffusion, coef = delta h c0)."""
    d = xs.shape[1]
    cut2, inv_h, cd = rcut * rcut, 1.0 / h, sigma / h ** (d + 1)
    for s in range(offs.shape[0] - 1):
        if not fl[s]:
            continue
        acc = 0.0
        for k in range(offs[s], offs[s + 1]):
            t = pt[k]
            if not fl[t]:
                continue
            r2 = 0.0
            for c in range(d):
                e = _image(xs[s, c] - xs[t, c], periodic[c], length[c])
                r2 += e * e
            if r2 >= cut2 or r2 == 0.0:
                continue
            r = np.sqrt(r2)
            g = -2.0 * coef * cd * _df(kcode, r * inv_h) / r * (rhos[t] - rhos[s])
            acc += ms[t] / rhos[t] * g
            out[t] -= ms[s] / rhos[s] * g
        out[s] += acc


@lazy_njit(cache=True, error_model="numpy")
def build_pairs(xs, vs, ms, fl, start, shape, periodic, length, rcut, kcode, sigma, h, wall_wall,
                walls_in, dcode, dens, offs, pt, wlist):
    """One walk over the bins: the partners t (pt (P,) int32, rows offs (N+1,)) of the pairs
    s < t (bin order) with |x_s - x_t| < rcut; wlist the indices of the fluid-wall pairs;
    wall-wall pairs only if wall_wall. Fused density (pairs with a wall only if walls_in):
    dcode 1 adds sum_t m_t W_st to dens (eq. 10.10), dcode 2 the continuity rate
    sum_t m_t (v_s - v_t) . grad_s W_st. xs, vs (N, 2), ms, fl (N,) in bin order; start
    (nbins+1,) bin pointers. Returns (P, fluid-wall pairs), or (-1, -1) when P would exceed
    len(pt)."""
    n, cap, k, nw = xs.shape[0], pt.shape[0], 0, 0
    cut2, inv_h = rcut * rcut, 1.0 / h
    cw, cd = sigma / (h * h), sigma / (h * h * h)
    per0, per1, L0, L1 = periodic[0], periodic[1], length[0], length[1]
    blo, bhi = np.empty(5, np.int64), np.empty(5, np.int64)
    occupancy = 0
    for b in range(shape[0] * shape[1]):
        occupancy = max(occupancy, start[b + 1] - start[b])
    ct, cr2 = np.empty(5 * occupancy, np.int64), np.empty(5 * occupancy)
    for b in range(shape[0] * shape[1]):
        if start[b] == start[b + 1]:
            continue
        c0 = b // shape[1]
        m = _forward(c0, b - c0 * shape[1], shape, periodic, start, blo, bhi)
        for s in range(start[b], start[b + 1]):
            offs[s] = k
            x0, x1, fs = xs[s, 0], xs[s, 1], fl[s]
            # candidates within the cutoff, compacted without a branch (the test is taken
            # for ~1 in 3 candidates: a branch there mispredicts often)
            nc = 0
            for q in range(m):
                for t in range(s + 1 if q == 0 else blo[q], bhi[q]):
                    d0, d1 = _image(x0 - xs[t, 0], per0, L0), _image(x1 - xs[t, 1], per1, L1)
                    r2 = d0 * d0 + d1 * d1
                    ct[nc], cr2[nc] = t, r2
                    nc += r2 < cut2
            acc = 0.0
            for c in range(nc):
                t = ct[c]
                ft = fl[t]
                if not (fs or ft or wall_wall):
                    continue
                if k == cap:
                    return -1, -1
                pt[k] = t
                if fs != ft:
                    wlist[nw] = k
                    nw += 1
                k += 1
                if dcode == 0 or not (walls_in or (fs and ft)):
                    continue
                r = np.sqrt(cr2[c])
                if dcode == 1:
                    W = cw * _f(kcode, r * inv_h)
                    acc += ms[t] * W
                    dens[t] += ms[s] * W
                elif r > 0:
                    d0, d1 = _image(x0 - xs[t, 0], per0, L0), _image(x1 - xs[t, 1], per1, L1)
                    proj = cd * _df(kcode, r * inv_h) / r * ((vs[s, 0] - vs[t, 0]) * d0 + (vs[s, 1] - vs[t, 1]) * d1)
                    acc += ms[t] * proj
                    dens[t] += ms[s] * proj
            dens[s] += acc
    offs[n] = k
    return k, nw


@lazy_njit(cache=True, error_model="numpy")
def max_move2(x, x_ref):
    """max_i |x_i - x_ref,i|^2 (x (N, 2)): the displacement since the pair list was built."""
    out = 0.0
    for i in range(x.shape[0]):
        d0, d1 = x[i, 0] - x_ref[i, 0], x[i, 1] - x_ref[i, 1]
        out = max(out, d0 * d0 + d1 * d1)
    return out


@functools.lru_cache(maxsize=None)
def density_loop(dcode, walls_in, kcode, per0, per1):
    """The density sums of build_pairs over a kept pair list, compiled for one density model
    (dcode 1: sum_t m_t W_st, eq. 10.10; 2: the continuity rate), wall treatment, kernel and
    pair of periodic axes (compile-time constants: 23 % faster than the same loop over runtime
    codes at 1e5 particles, an in-process A/B, docs/sph.md; cached on disk per combination).

    loop(offs, pt, xs, vs, ms, fl, length, rcut, sigma, h, dens, gws): pairs farther apart than
    rcut (the list's skin) are skipped; same order of summation as build_pairs. xs, vs (N, 2),
    ms, fl (N,) in bin order. With dcode 2 and len(gws) = len(pt), gws[k] = (dW/dr) / r of each
    pair within rcut is kept for the force loop of the same step (the same expression: it need
    not recompute the root and the kernel; 8 B a pair)."""

    ready(globals())  # the module's kernels compiled first: the closure calls them
    from numba import njit

    @njit(cache=True, error_model="numpy")
    def loop(offs, pt, xs, vs, ms, fl, length, rcut, sigma, h, dens, gws):
        cut2, inv_h = rcut * rcut, 1.0 / h
        cw, cd = sigma / (h * h), sigma / (h * h * h)
        L0, L1 = length[0], length[1]
        keep = dcode == 2 and gws.shape[0] == pt.shape[0]
        for s in range(offs.shape[0] - 1):
            x0, x1, fs, ms_ = xs[s, 0], xs[s, 1], fl[s], ms[s]
            v0, v1 = vs[s, 0], vs[s, 1]
            acc = 0.0
            for k in range(offs[s], offs[s + 1]):
                t = pt[k]
                d0, d1 = _image(x0 - xs[t, 0], per0, L0), _image(x1 - xs[t, 1], per1, L1)
                r2 = d0 * d0 + d1 * d1
                if r2 >= cut2:
                    continue
                r = np.sqrt(r2)
                if dcode == 1:
                    if not (walls_in or (fs and fl[t])):
                        continue
                    W = cw * _f(kcode, r * inv_h)
                    acc += ms[t] * W
                    dens[t] += ms_ * W
                elif r > 0:
                    gw = cd * _df(kcode, r * inv_h) / r
                    if keep:
                        gws[k] = gw
                    if not (walls_in or (fs and fl[t])):
                        continue
                    proj = gw * ((v0 - vs[t, 0]) * d0 + (v1 - vs[t, 1]) * d1)
                    acc += ms[t] * proj
                    dens[t] += ms_ * proj
                elif keep:
                    gws[k] = 0.0
            dens[s] += acc
    return loop


@lazy_njit(cache=True, error_model="numpy")
def dummy_sums(offs, pt, wlist, xs, fl, order, nf, periodic, length, kcode, sigma, h, rcut, p, rho, v, sw, sp, rr,
               sv):
    """Per wall particle w, over its fluid partners f (the fluid-wall pairs wlist): sw += W,
    sp += p_f W, rr += rho_f (x_w - x_f) W, sv += v_f W (Adami, Hu & Adams 2012, eqs. 22-28).
    xs, fl in bin order; p, rho (N,), v (N, 2) in particle order; sw, sp (Nw,), rr, sv (Nw, 2)
    indexed by wall (particle index - nf: the walls follow the fluid). The row s of pair k is
    found by bisection in offs; pairs farther apart than rcut (the list's skin) are skipped."""
    cw, cut2 = sigma / (h * h), rcut * rcut
    for q in range(wlist.shape[0]):
        k = wlist[q]
        s = np.searchsorted(offs, k, side="right") - 1
        t = pt[k]
        w, f = (t, s) if fl[s] else (s, t)
        r0 = _image(xs[w, 0] - xs[f, 0], periodic[0], length[0])
        r1 = _image(xs[w, 1] - xs[f, 1], periodic[1], length[1])
        if r0 * r0 + r1 * r1 >= cut2:
            continue
        W = cw * _f(kcode, np.sqrt(r0 * r0 + r1 * r1) / h)
        w, f = order[w] - nf, order[f]
        sw[w] += W
        sp[w] += p[f] * W
        rr[w, 0] += rho[f] * r0 * W
        rr[w, 1] += rho[f] * r1 * W
        sv[w, 0] += v[f, 0] * W
        sv[w, 1] += v[f, 1] * W


@lazy_njit(cache=True, error_model="numpy")
def gather_forces(order, rho, p, vv):
    """rho, p, vv in bin order and q = p / rho^2, one pass (the inputs of the force loop)."""
    n = order.shape[0]
    rs, ps, qs, vs = np.empty(n), np.empty(n), np.empty(n), np.empty((n, 2))
    for s in range(n):
        i = order[s]
        rs[s], ps[s] = rho[i], p[i]
        qs[s] = p[i] / (rho[i] * rho[i])
        vs[s, 0], vs[s, 1] = vv[i, 0], vv[i, 1]
    return rs, ps, qs, vs


@lazy_njit(cache=True, error_model="numpy")
def put_add(order, a, out):
    """out[order] += a for (N, 2) arrays."""
    for s in range(order.shape[0]):
        i = order[s]
        out[i, 0] += a[s, 0]
        out[i, 1] += a[s, 1]


@lazy_njit(cache=True, inline="always", error_model="numpy")
def _pair_force(t, d0, d1, r2, g0, g1, W, rho_s, v0s, v1s, q_s, R_s, rhos, vs, qs, Rs, pcode, vcode, tcode, h, c0,
                alpha, nu, rho0, lcode, lscale, lH, tn, w_dx):
    """(F0, F1) with a_s += m_t F, a_t -= m_s F: the symmetric pressure (qs = p / rho^2),
    Morris, Laplacian (10.11) and artificial viscosity, and the artificial stress (Rs);
    d = x_s - x_t, r2 = |d|^2, g = grad_s W_st; rho_s, v0s, v1s, q_s, R_s: particle s's values
    (loaded once per row of the list, not per pair)."""
    c = 0.0  # coefficient of grad W
    F0 = F1 = 0.0
    if pcode == P_SYMMETRIC:
        c -= q_s + qs[t]
    if vcode != 0:
        v0, v1 = v0s - vs[t, 0], v1s - vs[t, 1]
        if vcode == V_MORRIS:
            e = nu * (rho_s + rhos[t]) / (rho_s * rhos[t]) * (d0 * g0 + d1 * g1) / (r2 + 0.01 * h * h)
            F0, F1 = e * v0, e * v1
        elif vcode == V_LAPLACIAN:
            e = nu * rho0 * _lap(lcode, lscale, lH, np.sqrt(r2)) / (rho_s * rhos[t])
            F0, F1 = -e * v0, -e * v1
        else:
            # approaching pairs only; min() instead of a branch on the sign (unpredictable)
            mu = h * min(v0 * d0 + v1 * d1, 0.0) / (r2 + 0.01 * h * h)
            c += alpha * c0 * mu / (0.5 * (rho_s + rhos[t]))
    if tcode:
        c -= (R_s + Rs[t]) * (W / w_dx) ** tn
    return F0 + c * g0, F1 + c * g1


@functools.lru_cache(maxsize=None)
def force_loop(pcode, vcode, tcode, wcode, walls_in, transport):
    """The fused force loop compiled for one combination of declared models (compile-time
    constants: the loop holds only their arithmetic; one loop over runtime model codes ran 5x
    slower, measured; the kernel code and periodic axes stay runtime arguments: 3 % slower,
    one compile fewer per kernel and layout). Cached on disk per combination (numba's
    cache=True keys a closure by its values).

    loop(offs, pt, xs, fl, ms, rhos, ps, vs, qs, Rs, prm, length, kcode, per0, per1, As, gws, a, at): a (N, 2) +=
    the pair accelerations of the pressure, viscosity, tensile, wall and transport terms;
    at (N, 2) += the background-pressure acceleration of the transport velocity (Adami, Hu &
    Adams 2013). Pairs of two walls are skipped; pairs with a wall take part in the SPH sums
    only if walls_in, and feel the wall force (wcode) when not. qs = p / rho^2 and Rs (the
    artificial stress R) per particle; all arrays in bin order; the geometry of each pair
    (x_s - x_t, W, dW/dr) is recomputed from xs; pairs beyond prm["cut"] (the skin of a kept
    list) are skipped. gws (P,): the (dW/dr)/r that the density loop kept this step (used unless
    the artificial stress needs W too), or empty: recomputed."""
    volume = pcode == P_CHAPTER or pcode == P_ADAMI or transport
    pair = pcode == P_SYMMETRIC or vcode != 0 or tcode != 0

    ready(globals())  # the module's kernels compiled first: the closure calls them
    from numba import njit

    @njit(cache=True, error_model="numpy", fastmath=set(FORCE_FASTMATH))
    def loop(offs, pt, xs, fl, ms, rhos, ps, vs, qs, Rs, prm, length, kcode, per0, per1, As, gws, a, at):
        h, c0, alpha, nu, rho0 = prm[0], prm[1], prm[2], prm[3], prm[4]
        lcode, lscale, lH, tn, w_dx = int(prm[5]), prm[6], prm[7], prm[9], prm[10]
        sigma, cut2 = prm[16], prm[17] * prm[17]
        inv_h, cw, cd = 1.0 / h, sigma / (h * h), sigma / (h * h * h)
        L0, L1 = length[0], length[1]
        kept = gws.shape[0] == pt.shape[0]  # (dW/dr)/r of each pair from the density loop
        for s in range(offs.shape[0] - 1):
            a0 = a1 = 0.0
            fs, x0, x1, m_s = fl[s], xs[s, 0], xs[s, 1], ms[s]
            rho_s, q_s, R_s, v0s, v1s = rhos[s], qs[s], Rs[s], vs[s, 0], vs[s, 1]
            for k in range(offs[s], offs[s + 1]):
                t = pt[k]
                ft = fl[t]
                if not (fs or ft):
                    continue
                d0, d1 = _image(x0 - xs[t, 0], per0, L0), _image(x1 - xs[t, 1], per1, L1)
                r2 = d0 * d0 + d1 * d1
                if r2 >= cut2:  # in the list's skin
                    continue
                if not (walls_in or (fs and ft)):
                    if wcode:
                        _wall_force(s, t, d0, d1, r2, fl, prm, a)
                    continue
                if kept and not tcode:
                    gw = gws[k]
                else:
                    r = np.sqrt(r2)
                    gw = cd * _df(kcode, r * inv_h) / r if r > 0 else 0.0
                g0, g1 = gw * d0, gw * d1
                W = cw * _f(kcode, np.sqrt(r2) * inv_h) if tcode else 0.0
                if pair:
                    F0, F1 = _pair_force(t, d0, d1, r2, g0, g1, W, rho_s, v0s, v1s, q_s, R_s, rhos, vs, qs, Rs,
                                         pcode, vcode, tcode, h, c0, alpha, nu, rho0, lcode, lscale, lH, tn, w_dx)
                    a0 += ms[t] * F0
                    a1 += ms[t] * F1
                    a[t, 0] -= m_s * F0
                    a[t, 1] -= m_s * F1
                if volume:
                    _volume_terms(s, t, g0, g1, ms, rhos, ps, prm, pcode, transport, As, a, at)
            a[s, 0] += a0
            a[s, 1] += a1
    return loop


@lazy_njit(cache=True, error_model="numpy")
def _volume_terms(s, t, g0, g1, ms, rhos, ps, prm, pcode, transport, As, a, at):
    """The terms that are not m_t F / -m_s F: the chapter's gradient (10.9), Adami's
    volume-weighted pressure and the transport-velocity terms (Adami, Hu & Adams 2013)."""
    if pcode == P_CHAPTER:
        vs_, vt_ = ms[s] * ps[s] / rhos[s], ms[t] * ps[t] / rhos[t]
        a[s, 0] -= vt_ * g0 / rhos[s]
        a[s, 1] -= vt_ * g1 / rhos[s]
        a[t, 0] += vs_ * g0 / rhos[t]
        a[t, 1] += vs_ * g1 / rhos[t]
        return
    Vs, Vt = ms[s] / rhos[s], ms[t] / rhos[t]
    w2 = Vs * Vs + Vt * Vt
    c = 0.0
    if pcode == P_ADAMI:
        c -= (rhos[t] * ps[s] + rhos[s] * ps[t]) / (rhos[s] + rhos[t])
    f0, f1 = c * g0, c * g1
    if transport:
        f0 += 0.5 * ((As[s, 0, 0] + As[t, 0, 0]) * g0 + (As[s, 0, 1] + As[t, 0, 1]) * g1)
        f1 += 0.5 * ((As[s, 1, 0] + As[t, 1, 0]) * g0 + (As[s, 1, 1] + As[t, 1, 1]) * g1)
        pb = prm[15]
        at[s, 0] -= pb * w2 * g0 / ms[s]
        at[s, 1] -= pb * w2 * g1 / ms[s]
        at[t, 0] += pb * w2 * g0 / ms[t]
        at[t, 1] += pb * w2 * g1 / ms[t]
    a[s, 0] += w2 * f0 / ms[s]
    a[s, 1] += w2 * f1 / ms[s]
    a[t, 0] -= w2 * f0 / ms[t]
    a[t, 1] -= w2 * f1 / ms[t]


@lazy_njit(cache=True, error_model="numpy")
def _wall_force(s, t, d0, d1, r2, fl, prm, a):
    """Monaghan 1994 repulsion on the fluid particle of a fluid-wall pair closer than r0:
    f = D ((r0/r)^p1 - (r0/r)^p2) (x_f - x_w) / r^2, per unit mass; d = x_s - x_t."""
    D, r0, p1, p2 = prm[11], prm[12], prm[13], prm[14]
    if r2 >= r0 * r0 or r2 == 0.0:
        return
    q = r0 / np.sqrt(r2)
    c = D * (q ** p1 - q ** p2) / r2
    f = s if fl[s] else t
    sg = 1.0 if fl[s] else -1.0  # d points from t to s
    a[f, 0] += sg * c * d0
    a[f, 1] += sg * c * d1
