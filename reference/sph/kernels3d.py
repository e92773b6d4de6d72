"""Compiled SPH pair loops in 3D (numba): the 2D loops of reference/sph/kernels.py with a third
coordinate, kept apart so that the 2D loops (and every 2D result) stay as they are.

The same scheme: a binned counting sort (partival.reference.neighbors.Bins, bins of the listed
cutoff), one walk over each bin and the forward half of its 3 x 3 x 3 neighbourhood (13 bins
and itself) listing the partners t > s within the support plus a skin (CSR rows `offs`,
int32), and loops over that list that recompute x_s - x_t, W and dW/dr from the positions,
each term's arithmetic the same as its numpy statement in reference/sph/terms.py (equal to
round-off: tests/test_sph3d.py). Kernel shapes f(q) and the model codes are kernels.py's;
W = sigma_3 / h^3 f(q), dW/dr = sigma_3 / h^4 f'(q), lap W = scale / H^5 (f'' + 2 f'/q).
Not compiled in 3D: the transport velocity (2D only, refused in pre-flight).
"""
from __future__ import annotations

import functools

import numpy as np
from ..lazyjit import lazy_njit, ready

from .kernels import FORCE_FASTMATH, P_ADAMI, P_CHAPTER, P_SYMMETRIC, V_LAPLACIAN, V_MORRIS, _axis, _ddf, _df, _f, \
    _image

# the forward half of the 27 neighbours: (0,0,1), (0,1,-1..1), (1,-1..1,-1..1), the bin itself first
FORWARD = np.array([(0, 0, 0), (0, 0, 1)] + [(0, 1, c) for c in (-1, 0, 1)]
                   + [(1, b, c) for b in (-1, 0, 1) for c in (-1, 0, 1)], np.int64)


@lazy_njit(cache=True, error_model="numpy")
def gather_walk(order, x, vv, m, fl):
    """x, vv (N, 3), m, fl (N,) in bin order, one pass."""
    n = order.shape[0]
    xs, vs, ms, fs = np.empty((n, 3)), np.empty((n, 3)), np.empty(n), np.empty(n, np.bool_)
    for s in range(n):
        i = order[s]
        for k in range(3):
            xs[s, k], vs[s, k] = x[i, k], vv[i, k]
        ms[s], fs[s] = m[i], fl[i]
    return xs, vs, ms, fs


@lazy_njit(cache=True, inline="always", error_model="numpy")
def _forward(c0, c1, c2, shape, periodic, start, fwd, blo, bhi):
    """The particle ranges [blo, bhi) of the bin (c0, c1, c2) (first) and of its forward
    neighbours that hold particles; returns their count (kernels._forward in 3D)."""
    m = 0
    for k in range(fwd.shape[0]):
        d0 = _axis(c0, fwd[k, 0], shape[0], periodic[0])
        d1 = _axis(c1, fwd[k, 1], shape[1], periodic[1])
        d2 = _axis(c2, fwd[k, 2], shape[2], periodic[2])
        if d0 < 0 or d1 < 0 or d2 < 0:
            continue
        lin = (d0 * shape[1] + d1) * shape[2] + d2
        if k == 0 or start[lin] < start[lin + 1]:
            blo[m], bhi[m] = start[lin], start[lin + 1]
            m += 1
    return m


@lazy_njit(cache=True, error_model="numpy")
def build_pairs(xs, vs, ms, fl, start, shape, periodic, length, rcut, kcode, sigma, h, wall_wall,
                walls_in, dcode, dens, offs, pt, wlist, wrow, fwd):
    """kernels.build_pairs in 3D: the partners t of the pairs s < t (bin order) with
    |x_s - x_t| < rcut, the fluid-wall pairs in wlist and their rows s in wrow (dummy_sums reads
    them without a bisection in offs), the fused density (dcode 1 summation, 2 continuity rate)
    when there is no skin. Returns (P, fluid-wall pairs) or (-1, -1)."""
    n, cap, k, nw = xs.shape[0], pt.shape[0], 0, 0
    cut2, inv_h = rcut * rcut, 1.0 / h
    cw, cd = sigma / (h * h * h), sigma / (h * h * h * h)
    p0, p1, p2, L0, L1, L2 = periodic[0], periodic[1], periodic[2], length[0], length[1], length[2]
    nfw = fwd.shape[0]
    blo, bhi = np.empty(nfw, np.int64), np.empty(nfw, np.int64)
    nb = shape[0] * shape[1] * shape[2]
    occupancy = 0
    for b in range(nb):
        occupancy = max(occupancy, start[b + 1] - start[b])
    ct, cr2 = np.empty(nfw * occupancy, np.int64), np.empty(nfw * occupancy)
    for b in range(nb):
        if start[b] == start[b + 1]:
            continue
        c0 = b // (shape[1] * shape[2])
        c1 = (b // shape[2]) % shape[1]
        m = _forward(c0, c1, b % shape[2], shape, periodic, start, fwd, blo, bhi)
        for s in range(start[b], start[b + 1]):
            offs[s] = k
            x0, x1, x2, fs = xs[s, 0], xs[s, 1], xs[s, 2], fl[s]
            nc = 0
            for q in range(m):
                for t in range(s + 1 if q == 0 else blo[q], bhi[q]):
                    d0, d1 = _image(x0 - xs[t, 0], p0, L0), _image(x1 - xs[t, 1], p1, L1)
                    d2 = _image(x2 - xs[t, 2], p2, L2)
                    r2 = d0 * d0 + d1 * d1 + d2 * d2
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
                    wlist[nw], wrow[nw] = k, s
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
                    d0, d1 = _image(x0 - xs[t, 0], p0, L0), _image(x1 - xs[t, 1], p1, L1)
                    d2 = _image(x2 - xs[t, 2], p2, L2)
                    proj = cd * _df(kcode, r * inv_h) / r * ((vs[s, 0] - vs[t, 0]) * d0 + (vs[s, 1] - vs[t, 1]) * d1
                                                             + (vs[s, 2] - vs[t, 2]) * d2)
                    acc += ms[t] * proj
                    dens[t] += ms[s] * proj
            dens[s] += acc
    offs[n] = k
    return k, nw


@lazy_njit(cache=True, error_model="numpy")
def max_move2(x, x_ref):
    """max_i |x_i - x_ref,i|^2, x (N, 3)."""
    out = 0.0
    for i in range(x.shape[0]):
        d0, d1, d2 = x[i, 0] - x_ref[i, 0], x[i, 1] - x_ref[i, 1], x[i, 2] - x_ref[i, 2]
        out = max(out, d0 * d0 + d1 * d1 + d2 * d2)
    return out


@functools.lru_cache(maxsize=None)
def density_loop(dcode, walls_in, kcode, per0, per1, per2):
    """kernels.density_loop in 3D: loop(offs, pt, xs, vs, ms, fl, length, rcut, sigma, h, dens, gws)."""

    ready(globals())  # the module's kernels compiled first: the closure calls them
    from numba import njit

    @njit(cache=True, error_model="numpy")
    def loop(offs, pt, xs, vs, ms, fl, length, rcut, sigma, h, dens, gws):
        cut2, inv_h = rcut * rcut, 1.0 / h
        cw, cd = sigma / (h * h * h), sigma / (h * h * h * h)
        L0, L1, L2 = length[0], length[1], length[2]
        keep = dcode == 2 and gws.shape[0] == pt.shape[0]
        for s in range(offs.shape[0] - 1):
            x0, x1, x2, fs, ms_ = xs[s, 0], xs[s, 1], xs[s, 2], fl[s], ms[s]
            v0, v1, v2 = vs[s, 0], vs[s, 1], vs[s, 2]
            acc = 0.0
            for k in range(offs[s], offs[s + 1]):
                t = pt[k]
                d0, d1 = _image(x0 - xs[t, 0], per0, L0), _image(x1 - xs[t, 1], per1, L1)
                d2 = _image(x2 - xs[t, 2], per2, L2)
                r2 = d0 * d0 + d1 * d1 + d2 * d2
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
                    proj = gw * ((v0 - vs[t, 0]) * d0 + (v1 - vs[t, 1]) * d1 + (v2 - vs[t, 2]) * d2)
                    acc += ms[t] * proj
                    dens[t] += ms_ * proj
                elif keep:
                    gws[k] = 0.0
            dens[s] += acc
    return loop


@lazy_njit(cache=True, error_model="numpy")
def dummy_sums(wrow, pt, wlist, xs, fl, order, nf, periodic, length, kcode, sigma, h, rcut, p, rho, v, sw, sp, rr,
               sv):
    """kernels.dummy_sums in 3D (Adami, Hu & Adams 2012, eqs. 22-28): rr, sv (Nw, 3); the row s of
    each fluid-wall pair k = wlist[q] is wrow[q] (at 1e5 particles the 2D loop's bisection in offs
    cost as much as the density loop, measured)."""
    cw, cut2 = sigma / (h * h * h), rcut * rcut
    for q in range(wlist.shape[0]):
        k = wlist[q]
        s = wrow[q]
        t = pt[k]
        w, f = (t, s) if fl[s] else (s, t)
        r0 = _image(xs[w, 0] - xs[f, 0], periodic[0], length[0])
        r1 = _image(xs[w, 1] - xs[f, 1], periodic[1], length[1])
        r2 = _image(xs[w, 2] - xs[f, 2], periodic[2], length[2])
        d2 = r0 * r0 + r1 * r1 + r2 * r2
        if d2 >= cut2:
            continue
        W = cw * _f(kcode, np.sqrt(d2) / h)
        w, f = order[w] - nf, order[f]
        sw[w] += W
        sp[w] += p[f] * W
        rr[w, 0] += rho[f] * r0 * W
        rr[w, 1] += rho[f] * r1 * W
        rr[w, 2] += rho[f] * r2 * W
        for c in range(3):
            sv[w, c] += v[f, c] * W


@lazy_njit(cache=True, error_model="numpy")
def gather_forces(order, rho, p, vv):
    """rho, p, vv (N, 3) in bin order and q = p / rho^2, one pass."""
    n = order.shape[0]
    rs, ps, qs, vs = np.empty(n), np.empty(n), np.empty(n), np.empty((n, 3))
    for s in range(n):
        i = order[s]
        rs[s], ps[s] = rho[i], p[i]
        qs[s] = p[i] / (rho[i] * rho[i])
        for c in range(3):
            vs[s, c] = vv[i, c]
    return rs, ps, qs, vs


@lazy_njit(cache=True, error_model="numpy")
def put_add(order, a, out):
    """out[order] += a for (N, 3) arrays."""
    for s in range(order.shape[0]):
        i = order[s]
        for c in range(3):
            out[i, c] += a[s, c]


@lazy_njit(cache=True, inline="always", error_model="numpy")
def _lap(code, scale, H, r):
    """lap W (3D): Mueller's closed form (code 5: scale = 45/pi) or f'' + 2 f'/q (scale = sigma_3)."""
    q = r / H
    if code == 5:
        return scale / H ** 5 * max(1.0 - q, 0.0)
    radial = 2.0 * _df(code, q) / q if q > 0 else 2.0 * _ddf(code, q)
    return scale / H ** 5 * (_ddf(code, q) + radial)


@functools.lru_cache(maxsize=None)
def force_loop(pcode, vcode, tcode, wcode, walls_in):
    """kernels.force_loop in 3D (no transport velocity):
    loop(offs, pt, xs, fl, ms, rhos, ps, vs, qs, Rs, prm, length, kcode, per0, per1, per2, gws, a)."""
    chapter, adami = pcode == P_CHAPTER, pcode == P_ADAMI
    pair = pcode == P_SYMMETRIC or vcode != 0 or tcode != 0

    ready(globals())  # the module's kernels compiled first: the closure calls them
    from numba import njit

    @njit(cache=True, error_model="numpy", fastmath=set(FORCE_FASTMATH))
    def loop(offs, pt, xs, fl, ms, rhos, ps, vs, qs, Rs, prm, length, kcode, per0, per1, per2, gws, a):
        h, c0, alpha, nu, rho0 = prm[0], prm[1], prm[2], prm[3], prm[4]
        lcode, lscale, lH, tn, w_dx = int(prm[5]), prm[6], prm[7], prm[9], prm[10]
        D, rw0, pw1, pw2 = prm[11], prm[12], prm[13], prm[14]
        sigma, cut2 = prm[16], prm[17] * prm[17]
        inv_h, cw, cd = 1.0 / h, sigma / (h * h * h), sigma / (h * h * h * h)
        L0, L1, L2 = length[0], length[1], length[2]
        kept = gws.shape[0] == pt.shape[0]
        for s in range(offs.shape[0] - 1):
            a0 = a1 = a2 = 0.0
            fs, x0, x1, x2, m_s = fl[s], xs[s, 0], xs[s, 1], xs[s, 2], ms[s]
            rho_s, q_s, R_s = rhos[s], qs[s], Rs[s]
            v0s, v1s, v2s = vs[s, 0], vs[s, 1], vs[s, 2]
            for k in range(offs[s], offs[s + 1]):
                t = pt[k]
                ft = fl[t]
                if not (fs or ft):
                    continue
                d0, d1 = _image(x0 - xs[t, 0], per0, L0), _image(x1 - xs[t, 1], per1, L1)
                d2 = _image(x2 - xs[t, 2], per2, L2)
                r2 = d0 * d0 + d1 * d1 + d2 * d2
                if r2 >= cut2:
                    continue
                if not (walls_in or (fs and ft)):
                    if wcode and r2 < rw0 * rw0 and r2 > 0.0:  # Monaghan 1994 repulsion (kernels._wall_force)
                        qq = rw0 / np.sqrt(r2)
                        c = D * (qq ** pw1 - qq ** pw2) / r2
                        f = s if fs else t
                        sg = 1.0 if fs else -1.0
                        a[f, 0] += sg * c * d0
                        a[f, 1] += sg * c * d1
                        a[f, 2] += sg * c * d2
                    continue
                if kept and not tcode:
                    gw = gws[k]
                else:
                    r = np.sqrt(r2)
                    gw = cd * _df(kcode, r * inv_h) / r if r > 0 else 0.0
                g0, g1, g2 = gw * d0, gw * d1, gw * d2
                if pair:
                    c = 0.0  # coefficient of grad W (kernels._pair_force)
                    F0 = F1 = F2 = 0.0
                    if pcode == P_SYMMETRIC:
                        c -= q_s + qs[t]
                    if vcode != 0:
                        w0, w1, w2 = v0s - vs[t, 0], v1s - vs[t, 1], v2s - vs[t, 2]
                        if vcode == V_MORRIS:
                            e = nu * (rho_s + rhos[t]) / (rho_s * rhos[t]) * (d0 * g0 + d1 * g1 + d2 * g2) \
                                / (r2 + 0.01 * h * h)
                            F0, F1, F2 = e * w0, e * w1, e * w2
                        elif vcode == V_LAPLACIAN:
                            e = nu * rho0 * _lap(lcode, lscale, lH, np.sqrt(r2)) / (rho_s * rhos[t])
                            F0, F1, F2 = -e * w0, -e * w1, -e * w2
                        else:
                            mu = h * min(w0 * d0 + w1 * d1 + w2 * d2, 0.0) / (r2 + 0.01 * h * h)
                            c += alpha * c0 * mu / (0.5 * (rho_s + rhos[t]))
                    if tcode:
                        W = cw * _f(kcode, np.sqrt(r2) * inv_h)
                        c -= (R_s + Rs[t]) * (W / w_dx) ** tn
                    F0, F1, F2 = F0 + c * g0, F1 + c * g1, F2 + c * g2
                    a0 += ms[t] * F0
                    a1 += ms[t] * F1
                    a2 += ms[t] * F2
                    a[t, 0] -= m_s * F0
                    a[t, 1] -= m_s * F1
                    a[t, 2] -= m_s * F2
                if chapter:  # eq. (10.9), not antisymmetric
                    vs_, vt_ = m_s * ps[s] / rho_s, ms[t] * ps[t] / rhos[t]
                    a[s, 0] -= vt_ * g0 / rho_s
                    a[s, 1] -= vt_ * g1 / rho_s
                    a[s, 2] -= vt_ * g2 / rho_s
                    a[t, 0] += vs_ * g0 / rhos[t]
                    a[t, 1] += vs_ * g1 / rhos[t]
                    a[t, 2] += vs_ * g2 / rhos[t]
                elif adami:  # Adami, Hu & Adams 2013, eqs. 7-8
                    Vs, Vt = m_s / rho_s, ms[t] / rhos[t]
                    c = -(Vs * Vs + Vt * Vt) * (rhos[t] * ps[s] + rho_s * ps[t]) / (rho_s + rhos[t])
                    a[s, 0] += c * g0 / m_s
                    a[s, 1] += c * g1 / m_s
                    a[s, 2] += c * g2 / m_s
                    a[t, 0] -= c * g0 / ms[t]
                    a[t, 1] -= c * g1 / ms[t]
                    a[t, 2] -= c * g2 / ms[t]
            a[s, 0] += a0
            a[s, 1] += a1
            a[s, 2] += a2
    return loop
