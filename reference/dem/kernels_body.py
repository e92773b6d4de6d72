"""Compiled loops (numba) for the body force laws of reference/dem/body_terms.py: bonds with
optional dashpots, and the cohesive pair law with optional pair damping.

The array statements of the same laws are the terms' `force` functions (time.implementation = "numpy");
tests/test_dem_bodies.py checks the two agree to round-off. Each loop adds forces on i (and the
opposite on j) into F (N, 3) and returns (stored energy J, dissipated power W): the energy
budget of the run integrates the power over the steps.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _image(d, length, periodic):
    if periodic:
        return d - length * np.round(d / length)
    return d


@njit(cache=True)
def bond_forces(x, v, bi, bj, r0, alive, k, smax, eta, length, periodic, F):
    """Linear springs k (r - r0) plus dashpots eta (v_ij . e_ij) along the live bonds
    (Kelvin-Voigt); a bond whose strain (r - r0)/r0 exceeds smax (> 0) breaks for good first."""
    e = 0.0
    p = 0.0
    for b in range(bi.shape[0]):
        if not alive[b]:
            continue
        i, j = bi[b], bj[b]
        d0 = _image(x[i, 0] - x[j, 0], length[0], periodic[0])
        d1 = _image(x[i, 1] - x[j, 1], length[1], periodic[1])
        d2 = _image(x[i, 2] - x[j, 2], length[2], periodic[2])
        r = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        s = r - r0[b]
        if smax > 0.0 and s > smax * r0[b]:
            alive[b] = False
            continue
        vn = (d0 * (v[i, 0] - v[j, 0]) + d1 * (v[i, 1] - v[j, 1]) + d2 * (v[i, 2] - v[j, 2])) / r
        f = (-k * s - eta * vn) / r
        F[i, 0] += f * d0
        F[i, 1] += f * d1
        F[i, 2] += f * d2
        F[j, 0] -= f * d0
        F[j, 1] -= f * d1
        F[j, 2] -= f * d2
        e += 0.5 * k * s * s
        p += eta * vn * vn
    return e, p


@njit(cache=True)
def pair_law_forces(x, v, pairs, length, periodic, lj, eps, sig, rc, dpd, gamma, rcd, F):
    """Force-shifted Lennard-Jones (lj: epsilon, sigma, cutoff rc; LAMMPS lj/smooth/linear)
    and DPD dissipation -gamma (1 - r/rcd)^2 (e_ij . v_ij) e_ij (dpd; LAMMPS dpd/tstat at T = 0)
    over the Verlet-list pairs (P, 2)."""
    e = 0.0
    p = 0.0
    fc = ec = 0.0
    if lj:
        src = (sig / rc) ** 6
        fc = 24.0 * eps / rc * (2.0 * src * src - src)  # -phi'(rc)
        ec = 4.0 * eps * (src * src - src)
    reach = max(rc if lj else 0.0, rcd if dpd else 0.0)
    s2 = sig * sig
    for q in range(pairs.shape[0]):
        i, j = pairs[q, 0], pairs[q, 1]
        d0 = _image(x[i, 0] - x[j, 0], length[0], periodic[0])
        d1 = _image(x[i, 1] - x[j, 1], length[1], periodic[1])
        d2 = _image(x[i, 2] - x[j, 2], length[2], periodic[2])
        r2 = d0 * d0 + d1 * d1 + d2 * d2
        if r2 >= reach * reach:
            continue
        r = np.sqrt(r2)
        f = 0.0
        if lj and r < rc:
            sr2 = s2 / r2
            sr6 = sr2 * sr2 * sr2
            f += 24.0 * eps / r * (2.0 * sr6 * sr6 - sr6) - fc
            e += 4.0 * eps * (sr6 * sr6 - sr6) - ec + (r - rc) * fc
        if dpd and r < rcd:
            w = 1.0 - r / rcd
            vn = (d0 * (v[i, 0] - v[j, 0]) + d1 * (v[i, 1] - v[j, 1]) + d2 * (v[i, 2] - v[j, 2])) / r
            f -= gamma * w * w * vn
            p += gamma * w * w * vn * vn
        f /= r
        F[i, 0] += f * d0
        F[i, 1] += f * d1
        F[i, 2] += f * d2
        F[j, 0] -= f * d0
        F[j, 1] -= f * d1
        F[j, 2] -= f * d2
    return e, p
