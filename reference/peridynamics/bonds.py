"""Bond arrays of bond-based peridynamics (PMB): lattice, bond family, force kernel, stiffness.

Chapter 10.1.2 (Peridynamics): the integral momentum balance rho u'' = int_H f(eta, xi) dV_j
becomes the particle sum rho a_i = sum_j f_ij V_j over the bond family H_i = {j : |xi_ij| <= delta}
fixed in the reference configuration (Silling 2000, J. Mech. Phys. Solids 48:175; Silling &
Askari 2005, Comput. Struct. 83:1526). Bonds are stored once (half list, i < j):
bi, bj (B,) int64, r0 (B,) m, lam (B,) the partial-volume factor of the bond.

Arithmetic follows LAMMPS pair_style peri/pmb (src/PERI/pair_peri_pmb.cpp, see
docs/lammps.md) so that the same particles give the same trajectory to round-off:
force density f_i = sum_j -c s V_j lam_ij (x_i - x_j)/r, s = (r - r0)/r0 with |r - r0| < 2.2204e-16
set to 0; a bond breaks when s > min(s0_i, s0_j) (s0 from the previous evaluation) after its force
is added; then s0_i = max over the bonds that were alive of (s00 - alpha s), DBL_MAX without any.
"""
from __future__ import annotations

import numpy as np

from ..lazyjit import lazy_njit

NEAR_ZERO = 2.2204e-16  # LAMMPS PairPeri::NEAR_ZERO, m
DBL_MAX = np.finfo(float).max


def lattice(n, a, origin=(0.0, 0.0, 0.0)):
    """Simple-cubic sites (N, 3), m: x = origin + (i + 1/2) a, ordered x fastest (LAMMPS ids)."""
    i, j, k = np.meshgrid(*(np.arange(m) for m in n), indexing="ij")
    ijk = np.stack([i.ravel(order="F"), j.ravel(order="F"), k.ravel(order="F")], axis=1)
    return np.asarray(origin, float) + (ijk + 0.5) * a


def minimum_image(d, box, periodic):
    """Apply the minimum-image convention to separations d (..., 3) on the periodic axes.

    As LAMMPS Domain::minimum_image: one box length is added or removed when |d| > L/2.
    """
    for ax in range(3):
        if periodic[ax]:
            L = box[ax]
            c = d[..., ax]
            c[c > 0.5 * L] -= L
            c[c < -0.5 * L] += L
    return d


def family(x0, delta, a, box, periodic):
    """Bond family r0 <= delta of reference positions x0 (N, 3): (bi, bj, r0, lam), half list.

    lam is LAMMPS's partial-volume factor: -r0/a + 1 + (delta - a/2)/a when |r0 - delta| <= a/2,
    else 1 (the part of the sphere of site j inside the horizon, a linear approximation).
    """
    from scipy.spatial import cKDTree
    bs = [box[ax] if periodic[ax] else None for ax in range(3)]
    if any(b is not None for b in bs):
        if min(b for b in bs if b is not None) <= 2 * delta:
            raise RuntimeError(f"a periodic box side must exceed 2 delta = {2 * delta:g} m (the scene "
                               "check in Body comes first)")
        lo = x0.min(0) - a
        size = np.array([bs[ax] if bs[ax] is not None else x0[:, ax].max() - lo[ax] + 4 * delta + a
                         for ax in range(3)])
        tree = cKDTree(np.mod(x0 - lo, size), boxsize=size)
    else:
        tree = cKDTree(x0)
    pairs = tree.query_pairs(delta * (1 + 1e-12), output_type="ndarray")
    bi, bj = np.sort(pairs, axis=1).T
    d = minimum_image(x0[bi] - x0[bj], box, periodic)
    r0 = np.sqrt((d * d).sum(1))
    keep = r0 * r0 <= delta * delta  # LAMMPS: rsq <= cutsq
    bi, bj, r0 = bi[keep], bj[keep], r0[keep]
    order = np.lexsort((bj, bi))
    bi, bj, r0 = bi[order], bj[order], r0[order]
    half = 0.5 * a
    lam = np.where(np.abs(r0 - delta) <= half, (-1.0 / (2 * half)) * r0 + (1.0 + (delta - half) / (2 * half)), 1.0)
    return bi.astype(np.int64), bj.astype(np.int64), r0, lam


@lazy_njit(cache=True)
def pmb_force(x, bi, bj, r0, lam, vol, alive, s0, c, s00, alpha, box, periodic, fracture):
    """Bond force densities (N, 3), N/m^3, of the live bonds; breaks bonds and updates s0 in place.

    x (N, 3) m; vol (N,) m^3; alive (B,) bool; s0 (N,) critical stretch of the previous
    evaluation; c micromodulus, N/m^6. Returns (f, s0_new, n_broken_now).
    """
    n = x.shape[0]
    f = np.zeros((n, 3))
    s0_new = np.full(n, -np.inf)
    broken = 0
    for b in range(bi.shape[0]):
        if not alive[b]:
            continue
        i, j = bi[b], bj[b]
        d0 = x[i, 0] - x[j, 0]
        d1 = x[i, 1] - x[j, 1]
        d2 = x[i, 2] - x[j, 2]
        if periodic[0]:
            if d0 > 0.5 * box[0]:
                d0 -= box[0]
            elif d0 < -0.5 * box[0]:
                d0 += box[0]
        if periodic[1]:
            if d1 > 0.5 * box[1]:
                d1 -= box[1]
            elif d1 < -0.5 * box[1]:
                d1 += box[1]
        if periodic[2]:
            if d2 > 0.5 * box[2]:
                d2 -= box[2]
            elif d2 < -0.5 * box[2]:
                d2 += box[2]
        r = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        dr = r - r0[b]
        if abs(dr) < 2.2204e-16:
            dr = 0.0
        s = dr / r0[b]
        base = c * lam[b] * s
        fi = -(base * vol[j]) / r if r > 0.0 else 0.0
        fj = -(base * vol[i]) / r if r > 0.0 else 0.0
        f[i, 0] += d0 * fi
        f[i, 1] += d1 * fi
        f[i, 2] += d2 * fi
        f[j, 0] -= d0 * fj
        f[j, 1] -= d1 * fj
        f[j, 2] -= d2 * fj
        if fracture:
            if s > min(s0[i], s0[j]):
                alive[b] = False
                broken += 1
            t = s00 - alpha * s
            if t > s0_new[i]:
                s0_new[i] = t
            if t > s0_new[j]:
                s0_new[j] = t
    for i in range(n):
        if s0_new[i] == -np.inf:
            s0_new[i] = 1.7976931348623157e308
    return f, s0_new, broken


@lazy_njit(cache=True)
def pmb_energy(x, bi, bj, r0, lam, vol, alive, c, box, periodic):
    """Stored elastic energy sum over live bonds of c s^2 r0 lam V_i V_j / 2, J."""
    e = 0.0
    for b in range(bi.shape[0]):
        if not alive[b]:
            continue
        i, j = bi[b], bj[b]
        d = np.empty(3)
        for ax in range(3):
            d[ax] = x[i, ax] - x[j, ax]
            if periodic[ax]:
                if d[ax] > 0.5 * box[ax]:
                    d[ax] -= box[ax]
                elif d[ax] < -0.5 * box[ax]:
                    d[ax] += box[ax]
        r = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        s = (r - r0[b]) / r0[b]
        e += 0.5 * c * s * s * r0[b] * lam[b] * vol[i] * vol[j]
    return e


def contact_force(x, x0, vol, c, delta, a, box, periodic, flank=None, cut_pairs=()):
    """LAMMPS peri/pmb short-range repulsion (N, 3), N/m^3, between any pair closer than
    d_ij = min(0.9 |x0_i - x0_j|, 1.35 a): f = -15 c V_j (r - d_ij)/delta / r (x_i - x_j)
    (Silling, EMU theory manual 2005, p. 18, as cited in pair_peri_pmb.cpp). Pairs across a
    pre-crack (flank ids (fl, fr) in cut_pairs) feel none: LAMMPS gives those type pairs c = 0.
    The simple form, a pair search every call; Contact is the same with a Verlet list."""
    i, j, dij = _contact_pairs(x, x0, a, box, periodic, flank, cut_pairs, 1.35 * a)
    return _contact(x, i, j, dij, vol, c, delta, box, periodic)


class Contact:
    """contact_force with a Verlet list: the candidate pairs within 1.35 a + skin (skin = a/2),
    searched again once a site has moved skin/2 since the last search, so that every pair
    closer than 1.35 a is a candidate: the same forces as a search on every call."""

    def __init__(self, x0, vol, c, delta, a, box, periodic, flank=None, cut_pairs=()):
        self.args = (x0, a, box, periodic, flank, cut_pairs)
        self.vol, self.c, self.delta, self.box, self.periodic = vol, c, delta, box, periodic
        self.skin, self.built, self.searches = 0.5 * a, None, 0

    def __call__(self, x):
        if self.built is None or (((x - self.built) ** 2).sum(1)).max() > (0.5 * self.skin) ** 2:
            self.pairs = _contact_pairs(x, *self.args, 1.35 * self.args[1] + self.skin)
            self.built, self.searches = x.copy(), self.searches + 1
        return _contact(x, *self.pairs, self.vol, self.c, self.delta, self.box, self.periodic)


def contact_energy(x, x0, vol, c, delta, a, box, periodic, flank=None, cut_pairs=()):
    """The contact force's potential, J: sum over the pairs closer than d_ij of
    7.5 c V_i V_j (r - d_ij)^2 / delta (the force is its gradient; LAMMPS tallies the same)."""
    i, j, dij = _contact_pairs(x, x0, a, box, periodic, flank, cut_pairs, 1.35 * a)
    d = minimum_image(x[i] - x[j], box, periodic)
    gap = np.minimum(np.sqrt((d * d).sum(1)) - dij, 0.0)
    return float((7.5 * c * vol[i] * vol[j] * gap * gap / delta).sum())


def _contact_pairs(x, x0, a, box, periodic, flank, cut_pairs, reach):
    """(i, j, d_ij) of the pairs closer than `reach` at x, less those across a pre-crack."""
    from scipy.spatial import cKDTree
    if any(periodic):
        lo = np.min(x, 0) - a
        size = np.array([box[ax] if periodic[ax] else np.ptp(x[:, ax]) + 4 * a for ax in range(3)])
        tree = cKDTree(np.mod(x - lo, size), boxsize=size)
    else:
        tree = cKDTree(x)
    p = tree.query_pairs(reach, output_type="ndarray")
    i, j = (p[:, 0], p[:, 1]) if len(p) else (np.zeros(0, int), np.zeros(0, int))
    keep = np.ones(len(i), bool)
    for fl, fr in cut_pairs:
        fi, fj = flank[i], flank[j]
        keep &= ~(((fi == fl) & (fj == fr)) | ((fi == fr) & (fj == fl)))
    i, j = i[keep], j[keep]
    d0 = minimum_image(x0[i] - x0[j], box, periodic)
    return i, j, np.minimum(0.9 * np.sqrt((d0 * d0).sum(1)), 1.35 * a)


def _contact(x, i, j, dij, vol, c, delta, box, periodic):
    """The repulsion of the pairs (i, j) closer than their d_ij (the others feel none)."""
    f = np.zeros_like(x)
    d = minimum_image(x[i] - x[j], box, periodic)
    r = np.sqrt((d * d).sum(1))
    on = r < dij
    if not on.any():
        return f
    i, j, d, r, dij = i[on], j[on], d[on], r[on], dij[on]
    rk_i = (15.0 * c * vol[j]) * ((r - dij) / delta)
    rk_j = (15.0 * c * vol[i]) * ((r - dij) / delta)
    fi = np.where(r > 0, -rk_i / np.where(r > 0, r, 1.0), 0.0)
    fj = np.where(r > 0, -rk_j / np.where(r > 0, r, 1.0), 0.0)
    for ax in range(3):
        f[:, ax] += np.bincount(i, d[:, ax] * fi, len(x)) - np.bincount(j, d[:, ax] * fj, len(x))
    return f


def damage(bi, bj, vol, alive, n):
    """Damage per particle (N,): 1 - sum_live V_j / sum_all V_j (LAMMPS compute damage/atom)."""
    # one sequential sum per particle (as LAMMPS): equal volumes then give bit-identical damage
    idx, w = np.concatenate([bi, bj]), np.concatenate([vol[bj], vol[bi]])
    tot = np.bincount(idx, w, n)
    live = np.bincount(idx, w * np.concatenate([alive, alive]), n)
    out = np.zeros(n)
    ok = tot != 0
    out[ok] = 1.0 - live[ok] / tot[ok]
    return out


def stiffness(x0, bi, bj, r0, lam, vol, c, box, periodic):
    """Linearised PMB stiffness (3N, 3N) sparse, N/m^4 per unit volume: f = -K u (force density).

    Bond block k = c lam / r0 (e e^T) with e = xi/r0 (small-displacement limit of pmb_force);
    row i carries V_j, row j carries V_i (as the force densities do).
    """
    import scipy.sparse as sp
    n = len(x0)
    e = minimum_image(x0[bi] - x0[bj], box, periodic) / r0[:, None]
    k = (c * lam / r0)[:, None, None] * e[:, :, None] * e[:, None, :]  # (B, 3, 3)
    rows, cols, vals = [], [], []
    for p in range(3):
        for q in range(3):
            for (a_, b_, w, sgn) in ((bi, bi, vol[bj], 1.0), (bi, bj, vol[bj], -1.0),
                                     (bj, bj, vol[bi], 1.0), (bj, bi, vol[bi], -1.0)):
                rows.append(3 * a_ + p)
                cols.append(3 * b_ + q)
                vals.append(sgn * w * k[:, p, q])
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(3 * n, 3 * n))


def silling_askari_dt(bi, bj, r0, lam, vol, c, rho, n):
    """Silling-Askari stable step, s: min_i sqrt(2 rho / sum_j V_j C_ij), C_ij = c lam / |xi|
    (Silling & Askari 2005, Comput. Struct. 83:1526, eq. 14; a Gershgorin bound on w_max)."""
    w = c * lam / r0
    s = np.bincount(bi, w * vol[bj], n) + np.bincount(bj, w * vol[bi], n)
    return float(np.min(np.sqrt(2.0 * rho / s[s > 0]))) if np.any(s > 0) else np.inf
