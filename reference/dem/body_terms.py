"""DEM body force laws as effect models (chapter 10.2.1 "memoryless, bonds"; Problem 9.2): bonds
between lattice neighbours with optional dashpots (elastic and Kelvin-Voigt viscoelastic
bodies), a short-range cohesive pair law with pair damping (a fluid), and the rigid clump.

Each model declares everything that depends on its name: its array statement (`force`, the
time.implementation = "numpy" path), its compiled parameters (`kernel`, reference/dem/kernels_body.py),
what the pre-flight needs and its LAMMPS text (`lammps`).
"""
from __future__ import annotations

import numpy as np

from .. import effects as fx
from ..schema import Field, SceneError, nonnegative, positive

M = "dem"


# --- bonds -----------------------------------------------------------------------------------

@fx.term(M, "bond", "linear", stage="bond",
         params={"k": positive("bond stiffness k, N/m"),
                 "range": Field("float", 1.000001, "bond pairs with |x_i - x_j| < range (R_i + R_j) "
                                "at t = 0 (a body's nominal radius R)", low=0.0),
                 "break_stretch": Field("float", None, "a bond breaks for good when "
                                        "(r - r0)/r0 exceeds this strain; omitted: never", low=0.0)})
def bond(p, system):
    """Linear springs between particle pairs bonded at t = 0: F = k (r - r0) along the bond,
    energy k (r - r0)^2 / 2; optionally breaking by stretch (a bonded lattice, 10.2.4; LAMMPS
    bond_style bpm/spring, which takes k itself and r0 from the first configuration)."""
    from ..neighbors import pairs_within
    x0, R = system.x0, system.R_bond
    pr = pairs_within(x0, p["range"] * 2 * R.max(), system.lo, system.hi, system.periodic,
                      radii=p["range"] * R, skin=0.0)
    i, j = np.ascontiguousarray(pr[:, 0]), np.ascontiguousarray(pr[:, 1])  # the compiled loop's layout
    r0 = np.linalg.norm(system.image(x0[i] - x0[j]), axis=1)
    alive = np.ones(len(i), bool)
    k, smax = p["k"], p["break_stretch"]

    def force(x, v, eta=0.0):
        """Force on i (P, 3), stored energy J, dashpot power W; breaks bonds past smax."""
        dx = system.image(x[i] - x[j])
        r = np.linalg.norm(dx, axis=1)
        if smax is not None:
            alive[(r - r0) / r0 > smax] = False
        vn = np.einsum("pd,pd->p", dx, v[i] - v[j]) / r
        fmag = np.where(alive, -k * (r - r0) - eta * vn, 0.0)
        e = 0.5 * k * float(np.sum(np.where(alive, (r - r0) ** 2, 0.0)))
        return (fmag / r)[:, None] * dx, e, eta * float(np.sum(np.where(alive, vn * vn, 0.0)))

    def lammps(gamma):
        """bpm/spring (k, ecrit, gamma): `break no` keeps every bond (the reference breaks by
        stretch only, bpm/spring by |strain|: a breaking scene is n/a for LAMMPS)."""
        return ["bond_style bpm/spring break no smooth no overlay/pair yes",
                f"bond_coeff * {k!r} 1.0 {gamma!r}", "special_bonds lj 1 1 1 coul 1 1 1"]

    out = dict(pairs=pr, i=i, j=j, r0=r0, alive=alive, force=force, k=k,
               kernel=dict(k=k, smax=-1.0 if smax is None else smax))
    if smax is None:
        out["lammps"] = lammps
    else:
        out["lammps_na"] = ("a breaking bond: LAMMPS bpm/spring breaks at |strain| > ecrit (compression "
                            "too), the reference at stretch > break_stretch only")
    return out


@fx.term(M, "bond_damping", "dashpot", stage="bond", needs=("bond",),
         params={"eta": nonnegative("dashpot coefficient eta along each bond, kg/s")})
def dashpot(p, system):
    """A dashpot in parallel with every bond (Kelvin-Voigt): F = -eta (v_ij . e_ij) e_ij, power
    eta (v_ij . e_ij)^2 dissipated. A body mode of angular frequency w gets the damping ratio
    zeta = eta w / (2 k), since the dashpots and springs share one pattern (LAMMPS
    bpm/spring gamma)."""
    eta = p["eta"]
    return dict(eta=eta, kernel=dict(eta=eta), zeta=lambda k, w: eta * w / (2.0 * k), lammps=lambda: eta)


# --- a cohesive pair law and pair damping (a fluid) ------------------------------------------

def _lj(r, eps, sig):
    """(phi, -phi', phi'') of 4 eps ((sig/r)^12 - (sig/r)^6), J, N, N/m."""
    s6 = (sig / r) ** 6
    return 4 * eps * (s6 * s6 - s6), 24 * eps / r * (2 * s6 * s6 - s6), 24 * eps / r ** 2 * (26 * s6 * s6 - 7 * s6)


@fx.term(M, "cohesion", "lennard_jones", stage="cohesion",
         params={"epsilon": positive("well depth epsilon, J"), "sigma": positive("sigma, m"),
                 "cutoff": Field("float", 2.5, "cutoff r_c / sigma", low=2.0 ** (1 / 6))})
def lennard_jones(p, system):
    """Force-shifted Lennard-Jones between every pair closer than r_c (Allen & Tildesley 1987
    sec. 5.2.3; LAMMPS lj/smooth/linear): E = phi(r) - phi(r_c) - (r - r_c) phi'(r_c),
    phi = 4 eps ((sigma/r)^12 - (sigma/r)^6), so force and energy both vanish at r_c.
    Stiffest pair: phi''(r*) at the closest approach r* of a head-on pair at speed v,
    E(r*) = m* v^2 / 2."""
    eps, sig = p["epsilon"], p["sigma"]
    rc = p["cutoff"] * sig
    ec, fc, _ = _lj(rc, eps, sig)

    def force(x, v, pr):
        dx = system.image(x[pr[:, 0]] - x[pr[:, 1]])
        r = np.linalg.norm(dx, axis=1)
        on = r < rc
        e, f, _ = _lj(np.where(on, r, rc), eps, sig)
        e = float(np.sum(np.where(on, e - ec + (r - rc) * fc, 0.0)))
        return (np.where(on, f - fc, 0.0) / r)[:, None] * dx, e, 0.0

    def tangent(meff, v):
        from scipy.optimize import brentq
        rm = 2 ** (1 / 6) * sig
        energy = lambda r: _lj(r, eps, sig)[0] - ec + (r - rc) * fc - 0.5 * meff * v * v
        rs = brentq(energy, 0.5 * sig, rm) if energy(0.5 * sig) > 0 else 0.5 * sig
        return float(_lj(rs, eps, sig)[2]), rs

    return dict(cutoff=rc, force=force, tangent=tangent, kernel=dict(eps=eps, sig=sig, rc=rc),
                lammps=lambda: (f"lj/smooth/linear {rc!r}", f"{eps!r} {sig!r}"))


@fx.term(M, "pair_damping", "dpd", stage="cohesion",
         params={"gamma": nonnegative("friction coefficient gamma, kg/s"),
                 "cutoff": positive("cutoff r_c, m")})
def dpd(p, system):
    """Dissipative particle dynamics friction without its random force (temperature 0):
    F = -gamma (1 - r/r_c)^2 (e_ij . v_ij) e_ij for r < r_c (Hoogerbrugge & Koelman 1992,
    Europhys. Lett. 19:155; Groot & Warren 1997, J. Chem. Phys. 107:4423; LAMMPS dpd/tstat 0 0)."""
    gamma, rc = p["gamma"], p["cutoff"]

    def force(x, v, pr):
        dx = system.image(x[pr[:, 0]] - x[pr[:, 1]])
        r = np.linalg.norm(dx, axis=1)
        w = np.where(r < rc, 1.0 - r / rc, 0.0)
        vn = np.einsum("pd,pd->p", dx, v[pr[:, 0]] - v[pr[:, 1]]) / r
        return (-gamma * w * w * vn / r)[:, None] * dx, 0.0, gamma * float(np.sum(w * w * vn * vn))

    return dict(cutoff=rc, force=force, gamma=gamma, kernel=dict(gamma=gamma, rc=rc),
                lammps=lambda: (f"dpd/tstat 0.0 0.0 {rc!r} 12345", f"{gamma!r} {rc!r}"))


# --- rigid bodies ----------------------------------------------------------------------------

@fx.term(M, "rigid", "clump", stage="constraint")
def clump(p, system):
    """The body moves as one rigid clump: the summed forces and torques of its spheres drive
    the centre of mass and the angular momentum (velocity Verlet), the orientation is a
    quaternion advanced by LAMMPS's Richardson iteration (reference/dem/rigid.py; LAMMPS
    fix rigid/small). The spheres' own inertia 2/5 m R^2 counts in the body's, and a contact
    on a body sphere sees the body's mass (as LAMMPS pair granular and fix wall/gran do)."""
    if np.any(system.body < 0):
        raise SceneError(system.path, "effects.rigid.model", "a rigid clump needs the body layout "
                         "(geometry.layout = 'body')", ("body",))
    from .rigid import Clump
    c = Clump(system)
    return dict(clump=c, lammps=lambda: ["fix rigid all rigid/small molecule"])
