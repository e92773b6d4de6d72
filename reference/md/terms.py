"""Molecular-dynamics effect models (Verlet 1967; Allen & Tildesley 2017 ch. 1-3, 12): the
Lennard-Jones pair force with a cutoff, its analytic long-range (tail) corrections, and a
Langevin thermostat. Reduced LJ units throughout: lengths in sigma, energies in epsilon,
masses in m, time tau = sigma sqrt(m / epsilon), temperature epsilon / k_B.

The pair law u(r) = 4 eps [(sigma/r)^12 - (sigma/r)^6] acts for r < r_c:
  lj_cut          truncated: u(r) inside r_c, 0 beyond (LAMMPS `pair_style lj/cut`);
  lj_cut_shifted  truncated and shifted: u(r) - u(r_c), continuous energy
                  (`pair_modify shift yes`).
Both give the same force, F(r) = -u'(r) r_hat for r < r_c (the jump of the truncated energy at
r_c exerts no force in MD).
"""
from __future__ import annotations

import numpy as np

from .. import effects as fx
from ..schema import Field, positive

M = "md"

PAIR = {"epsilon": positive("well depth eps, energy unit", 1.0),
        "sigma": positive("length scale sigma, length unit", 1.0),
        "cutoff": positive("cutoff radius r_c, length (LAMMPS's default bench: 2.5)", 2.5)}


def lj(r, eps, sigma):
    """u(r) = 4 eps [(s/r)^12 - (s/r)^6] (Lennard-Jones 1924; Allen & Tildesley)."""
    s6 = (sigma / r) ** 6
    return 4.0 * eps * s6 * (s6 - 1.0)


def lj_curvature(r, eps, sigma):
    """u''(r) = 4 eps (156 s^12 / r^14 - 42 s^6 / r^8), energy / length^2."""
    s6 = (sigma / r) ** 6
    return 4.0 * eps * (156.0 * s6 * s6 - 42.0 * s6) / (r * r)


def _pair(p, shifted: bool):
    eps, sigma, rc = p["epsilon"], p["sigma"], p["cutoff"]
    return dict(epsilon=eps, sigma=sigma, cutoff=rc, shift=float(lj(rc, eps, sigma)) if shifted else 0.0,
                energy=lambda r: lj(r, eps, sigma) - (lj(rc, eps, sigma) if shifted else 0.0),
                curvature=lambda r: lj_curvature(r, eps, sigma),
                lammps=(f"pair_style lj/cut {rc!r}", f"pair_coeff 1 1 {eps!r} {sigma!r} {rc!r}",
                        f"pair_modify shift {'yes' if shifted else 'no'}"))


@fx.term(M, "pair", "lj_cut", stage="pair", params=PAIR, needs=("pairs",))
def lj_cut(p, system):
    """Truncated Lennard-Jones: u(r) for r < r_c, 0 beyond; the energy jumps by -u(r_c) when a
    pair crosses r_c, so NVE conserves it only to that jump (LAMMPS `lj/cut`)."""
    return _pair(p, False)


@fx.term(M, "pair", "lj_cut_shifted", stage="pair", params=PAIR, needs=("pairs",))
def lj_cut_shifted(p, system):
    """Truncated and shifted Lennard-Jones: u(r) - u(r_c) for r < r_c, continuous energy, the
    same force (Allen & Tildesley; LAMMPS `lj/cut` + `pair_modify shift yes`)."""
    return _pair(p, True)


def tail_energy(rho, eps, sigma, rc):
    """Long-range energy per particle, u_LRC = (8/3) pi rho eps sigma^3 [(1/3)(s/rc)^9 - (s/rc)^3]
    (g(r) = 1 beyond r_c; Allen & Tildesley)."""
    q = sigma / rc
    return 8.0 / 3.0 * np.pi * rho * eps * sigma ** 3 * (q ** 9 / 3.0 - q ** 3)


def tail_pressure(rho, eps, sigma, rc):
    """Long-range pressure, P_LRC = (16/3) pi rho^2 eps sigma^3 [(2/3)(s/rc)^9 - (s/rc)^3]
    (Allen & Tildesley)."""
    q = sigma / rc
    return 16.0 / 3.0 * np.pi * rho * rho * eps * sigma ** 3 * (2.0 * q ** 9 / 3.0 - q ** 3)


@fx.term(M, "tail", "analytic", stage="tail", needs=("pair",))
def tail(p, system):
    """Analytic long-range corrections for the interactions beyond r_c (g = 1 there): N u_LRC
    added to the potential energy and P_LRC to the pressure; no force (LAMMPS
    `pair_modify tail yes`). Applies to the truncated (unshifted) energy."""
    pair = system.pair
    rho = system.n / system.volume
    e = system.n * tail_energy(rho, pair["epsilon"], pair["sigma"], pair["cutoff"])
    return dict(energy=float(e), pressure=float(tail_pressure(rho, pair["epsilon"], pair["sigma"], pair["cutoff"])),
                lammps=("pair_modify tail yes",))


@fx.term(M, "thermostat", "langevin", stage="thermostat",
         params={"temperature": positive("bath temperature T, epsilon / k_B"),
                 "damp": positive("damping time 1/gamma, tau (LAMMPS fix langevin's damp)", 1.0),
                 "seed": Field("int", 1, "random seed of the bath", low=0)})
def langevin(p, system):
    """Langevin bath: F = -gamma m v + sqrt(2 gamma m k_B T / dt) xi, xi ~ N(0, 1) per component
    and step (the fluctuation-dissipation theorem; Allen & Tildesley 2017; Schneider & Stoll
    1978, Phys. Rev. B 17:1302, the scheme of LAMMPS fix langevin). In velocity Verlet the drag sees the half-step velocity, as LAMMPS's
    `fix langevin` with `fix nve` does; canonical to O(dt)."""
    gamma, kT, dt = 1.0 / p["damp"], p["temperature"], system.dt
    rng = np.random.default_rng(p["seed"])
    amp = np.sqrt(2.0 * gamma * system.m * kT / dt)[:, None]
    gm = (gamma * system.m)[:, None]

    def force(v):
        return -gm * v + amp * rng.standard_normal(v.shape)

    lammps = (f"fix bath all langevin {kT!r} {kT!r} {p['damp']!r} {p['seed'] + 1}",)  # seed > 0
    return dict(force=force, gamma=gamma, temperature=kT, lammps=lammps)
