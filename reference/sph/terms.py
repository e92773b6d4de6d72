"""SPH effect models (chapter 10.1.1): density, equation of state, walls, pressure, viscosity,
gravity. Each factory returns `apply(S)` acting on the per-step `State` of partival.reference.sph; the
stage order is density -> pressure -> boundary -> force.

Pair conventions: i, j (P,) with i < j, dx = x_i - x_j (P, d), r (P,), W (P,), dW = dW/dr (P,),
gW = grad_i W_ij = dW dx / r (P, d), d = 2 or 3 (every term is written for either, except the
transport velocity: 2D). Sums over pairs are scattered with np.bincount to both
ends (Newton's third law holds pair by pair for the symmetric forms).
"""
from __future__ import annotations

import numpy as np

from .. import effects as fx
from ..schema import Field, SceneError, positive
from . import kernels as K
from ..lazyjit import lazy_njit

M = "sph"


@lazy_njit(cache=True)
def _scatter1(i, j, vi, vj, out):
    for p in range(i.shape[0]):
        out[i[p]] += vi[p]
        out[j[p]] += vj[p]
    return out


@lazy_njit(cache=True)
def _scatter2(i, j, vi, vj, out):
    for p in range(i.shape[0]):
        a, b = i[p], j[p]
        for k in range(vi.shape[1]):
            out[a, k] += vi[p, k]
            out[b, k] += vj[p, k]
    return out


def _scatter(i, j, vi, vj, out):
    return (_scatter1 if out.ndim == 1 else _scatter2)(i, j, vi, vj, out)


def scatter(S, i_val, j_val=None):
    """(N,) or (N, d): sum of i_val over pairs at i plus j_val at j (j_val defaults to i_val).
    A numba loop: 3-4x faster than np.bincount per component at 1e5 pairs (measured)."""
    j_val = i_val if j_val is None else j_val
    out = np.zeros((S.n,) + i_val.shape[1:])
    return _scatter(S.i, S.j, np.ascontiguousarray(i_val, float), np.ascontiguousarray(j_val, float), out)


# --- density (stage "density") ---------------------------------------------------------------

@fx.term(M, "density", "summation", stage="density", needs=("pairs",))
def summation(p, S):
    """Density by summation, eq. (10.10): rho_i = sum_j m_j W_ij (self term included)."""
    def apply(S):
        mW = S.W
        S.rho[:] = S.m * S.w0 + scatter(S, S.m[S.j] * mW, S.m[S.i] * mW)

    def fast(S, P):
        S.rho[:] = S.m * S.w0 + P.dens
    return dict(apply=apply, fast=fast, dcode=1)


def continuity_rate(S):
    """D rho_i / Dt = sum_j m_j (v_i - v_j) . grad_i W_ij (N,), the numpy statement."""
    vij = S.vv[S.i] - S.vv[S.j]
    proj = (vij * S.gW).sum(1)
    return scatter(S, S.m[S.j] * proj, S.m[S.i] * proj)


@fx.term(M, "density", "continuity", stage="density", needs=("pairs",))
def continuity(p, S):
    """Continuity equation D rho_i / Dt = sum_j m_j (v_i - v_j) . grad_i W_ij (Monaghan 1992,
    ARA&A 30:543, eq. 2.14), integrated with the step: rho(t+dt) = rho(t) + dt D rho/Dt at the
    new positions (first order; the density needs no kernel sum over a free surface)."""
    def integrate(S, drho):
        S.drho = drho
        if not S.first:
            k = S.integrated_slice()
            S.rho[k] += S.dt * S.drho[k]
    return dict(apply=lambda S: integrate(S, continuity_rate(S)),
                fast=lambda S, P: integrate(S, P.dens), dcode=2)


@fx.term(M, "density", "continuity_half_step", stage="density", needs=("pairs",),
         params={"velocity": Field("str", "extrapolated", "velocity the continuity and viscous terms see: "
                                   "fix sph's v(n) + dt a(n), or the integrator's half-step v(n+1/2)",
                                   ("extrapolated", "half_step"))})
def continuity_half_step(p, S):
    """The continuity equation (as `continuity`) integrated the way LAMMPS's fix sph and fix
    sph/stationary do (src/SPH/fix_sph.cpp; Ganzenmueller et al., LAMMPS SPH user guide 2011),
    with velocity Verlet: the pressure at x(n+1) comes from the half-step density
    rho(n+1/2) = rho(n) + dt/2 drho(n), then rho(n+1) = rho(n+1/2) + dt/2 drho(n+1); the
    continuity and viscous terms see the extrapolated velocity v(n) + dt a(n) (velocity =
    "half_step": the integrator's v(n+1/2) instead). The density lags the positions by half a
    step: the delayed restoring force drives the acoustic modes (docs/sph.md, the LAMMPS
    hydrostatic tank)."""
    if S.integrator != "velocity_verlet":
        raise SceneError(S.path, "time.integrator", "effects.density = continuity_half_step is "
                         "fix sph's velocity-Verlet scheme: it needs time.integrator = velocity_verlet",
                         ("velocity_verlet",))
    last = {"drho": None}

    extrapolate = p["velocity"] == "extrapolated"

    def vest(S):  # v(n+1/2) + dt/2 a(n) = v(n) + dt a(n), before the pairs are summed
        if extrapolate and S.a_prev is not None:
            S.vv[: S.nf] = S.v[: S.nf] + 0.5 * S.dt * S.a_prev

    def integrate(S, drho):
        if last["drho"] is not None:
            k = S.integrated_slice()
            S.rho[k] += 0.5 * S.dt * last["drho"][k]
        S.drho = last["drho"] = drho

    def after(S):
        if not S.first:
            k = S.integrated_slice()
            S.rho[k] += 0.5 * S.dt * S.drho[k]
    return dict(apply=lambda S: integrate(S, continuity_rate(S)), fast=lambda S, P: integrate(S, P.dens),
                dcode=2, before=vest, after=after)


# --- density diffusion (stage "diffusion") ---------------------------------------------------

def delta_rate(S, coef):
    """delta-SPH's diffusive term of Molteni & Colagrossi 2009 (Comput. Phys. Commun. 180:861, eq. 7;
    the form of Antuono et al. 2010, Comput. Phys. Commun. 181:532, without their renormalised
    gradient): D_i = coef sum_j (m_j / rho_j) psi_ij . grad_i W_ij, psi_ij = 2 (rho_j - rho_i)
    x_ji / r^2, over the fluid-fluid pairs (N,), kg/m^3/s; coef = delta h c0."""
    ff = S.is_fluid[S.i] & S.is_fluid[S.j]
    i, j = S.i[ff], S.j[ff]
    g = -2.0 * coef * (S.dW[ff] / np.where(S.r[ff] > 0, S.r[ff], 1.0)) * (S.rho[j] - S.rho[i])
    out = np.zeros(S.n)
    return _scatter1(i, j, S.m[j] / S.rho[j] * g, -S.m[i] / S.rho[i] * g, out)


@fx.term(M, "diffusion", "delta_sph", stage="diffusion", needs=("pairs",),
         params={"delta": positive("delta (dimensionless; 0.1 in Molteni & Colagrossi 2009 and "
                                   "Antuono et al. 2010)", 0.1)})
def delta_diffusion(p, S):
    """delta-SPH density diffusion (Molteni & Colagrossi 2009), against acoustic pressure noise.

    D_i of delta_rate is added after the continuity step, rho_i += dt D_i(rho), fluid only (the dummy walls take their
    density from the wall pressure); needs effects.density = "continuity" (checked in pre-flight).
    Without the renormalisation the term does not vanish on a hydrostatic density gradient: it
    diffuses the column's stratification at the rate delta h c0 / H^2 (docs/sph.md)."""
    coef = p["delta"] * S.h * S.c0

    def integrate(S, D):
        if not S.first:
            S.rho[: S.nf] += S.dt * D[: S.nf]

    def fast(S, P):
        rhos = K.take(P.order, S.rho)
        out = np.zeros(S.n)
        K.delta_loop(P.offs, P.pt, P.xs, P.fl, P.ms, rhos, P.periodic, P.hi - P.lo, P.kcode, P.sigma, S.h, P.cut,
                     coef, out)
        integrate(S, P.unsort(out))
    return dict(apply=lambda S: integrate(S, delta_rate(S, coef)), fast=fast)


# --- equation of state (stage "pressure") ----------------------------------------------------

EOS_PARAMS = {"c0": positive("artificial sound speed c0, m/s"),
              "p_background": Field("float", 0.0, "background pressure added to p, Pa")}


@fx.term(M, "eos", "tait", stage="pressure",
         params=dict(EOS_PARAMS, gamma=positive("Tait exponent gamma", 7.0)))
def tait(p, S):
    """Tait (Batchelor 1967; Monaghan 1994, J. Comput. Phys. 110:399): p = B ((rho/rho0)^gamma - 1)
    + p_b with B = rho0 c0^2 / gamma, so dp/drho = c0^2 at rho0."""
    g, rho0, pb = p["gamma"], S.rho0, p["p_background"]
    B = rho0 * p["c0"] ** 2 / g
    S.eos = lambda rho: B * ((rho / rho0) ** g - 1) + pb
    S.eos_inverse = lambda pr: rho0 * np.clip((pr - pb) / B + 1, 1e-6, None) ** (1 / g)
    gi = int(g) if float(g).is_integer() else -1  # compiled: x^7 by multiplications, not pow()
    return dict(apply=lambda S: S.p.__setitem__(slice(None), S.eos(S.rho)),
                fast=lambda S, P: K.tait(S.rho, rho0, B, g, gi, pb, S.p))


@fx.term(M, "eos", "linear", stage="pressure", params=dict(EOS_PARAMS))
def linear_eos(p, S):
    """Linear (isothermal) EOS p = c0^2 (rho - rho0) + p_b (Morris, Fox & Zhu 1997)."""
    c2, rho0, pb = p["c0"] ** 2, S.rho0, p["p_background"]
    S.eos = lambda rho: c2 * (rho - rho0) + pb
    S.eos_inverse = lambda pr: rho0 + (pr - pb) / c2
    return dict(apply=lambda S: S.p.__setitem__(slice(None), S.eos(S.rho)))


# --- walls (stage "boundary") ----------------------------------------------------------------

def dummy_finish(S, sw, sp, rr, sv, push_only=False):
    """Wall pressure, density and no-slip velocity from the Shepard sums over the fluid
    partners of each wall particle: sw, sp (Nw,), rr, sv (Nw, 2); push_only: the wall pressure
    at least the rest pressure p(rho0)."""
    wall = slice(S.nf, None)  # walls follow the fluid
    ok = sw > 0
    safe = np.where(ok, sw, 1.0)
    pw = (sp + rr @ S.g) / safe  # walls do not accelerate (a_w = 0)
    if push_only:
        pw = np.maximum(pw, S.eos(S.rho0))
    S.p[wall] = np.where(ok, pw, S.eos(S.rho0))
    S.rho[wall] = np.where(ok, S.eos_inverse(S.p[wall]), S.rho0)
    S.vv[wall] = np.where(ok[:, None], 2 * S.v[wall] - sv / safe[:, None], S.v[wall])


@fx.term(M, "walls", "dummy", stage="boundary", needs=("pairs",),
         params={"push_only": Field("bool", False, "clip the wall pressure from below at the rest pressure "
                                    "p(rho0): a wall pushes the fluid but never pulls it (a free surface's "
                                    "slight tension mirrored into the wall draws lone particles through it)")})
def dummy_walls(p, S):
    """Dummy wall particles of Adami, Hu & Adams 2012 (J. Comput. Phys. 231:7057, eqs. 22-28):
    p_w = (sum_f p_f W_wf + (g - a_w) . sum_f rho_f (x_w - x_f) W_wf) / sum_f W_wf,
    rho_w from the inverse EOS, and the no-slip velocity 2 v_w - sum_f v_f W_wf / sum_f W_wf
    seen by the viscous term. Walls without fluid neighbours keep rho0 and the wall velocity.
    push_only: p_w >= p(rho0) (the mirrored tension of a free surface would pull fluid into
    the wall; docs/sph.md, the 3D column)."""
    push = bool(p["push_only"])
    def apply(S):
        n, nf = S.n, S.nf
        fi, fj = S.is_fluid[S.i], S.is_fluid[S.j]
        a = fi & ~fj  # i fluid, j wall
        b = ~fi & fj  # i wall, j fluid
        w_idx = np.concatenate([S.j[a], S.i[b]])
        f_idx = np.concatenate([S.i[a], S.j[b]])
        Wp = np.concatenate([S.W[a], S.W[b]])
        r_wf = np.concatenate([-S.dx[a], S.dx[b]])
        sw = np.bincount(w_idx, Wp, n)[nf:]
        sp_ = np.bincount(w_idx, S.p[f_idx] * Wp, n)[nf:]
        rr = np.column_stack([np.bincount(w_idx, S.rho[f_idx] * r_wf[:, k] * Wp, n)[nf:] for k in range(S.d)])
        sv = np.column_stack([np.bincount(w_idx, S.v[f_idx, k] * Wp, n)[nf:] for k in range(S.d)])
        dummy_finish(S, sw, sp_, rr, sv, push)

    def fast(S, P):
        dummy_finish(S, *P.dummy_sums(S), push)
    return dict(apply=apply, fast=fast)


@fx.term(M, "walls", "fixed", stage="boundary", needs=("pairs",))
def fixed_walls(p, S):
    """Fixed wall particles: they take part in the density (summed, or integrated with the
    continuity equation like LAMMPS's fix sph/stationary) and the EOS, and move with the
    prescribed wall velocity, which the viscous term sees (Morris, Fox & Zhu 1997 without
    their extrapolated artificial velocity)."""
    S.integrated[:] = True  # the continuity model integrates the wall density too
    S.wall_wall = True  # their own density sums over their wall neighbours too
    return dict(apply=lambda S: None, fast=lambda S, P: None)


REPULSIVE = {"D": positive("strength D, m^2/s^2 (Monaghan: of the order of the largest v^2, e.g. 5 g H)"),
             "r0": positive("range r0 / dx (the force acts for r < r0)", 1.0),
             "p1": positive("repulsive exponent p1", 12.0), "p2": positive("attractive exponent p2", 4.0)}


@fx.term(M, "walls", "repulsive", stage="boundary", needs=("pairs",), params=dict(REPULSIVE))
def repulsive_walls(p, S):
    """Repulsive boundary particles of Monaghan 1994 (J. Comput. Phys. 110:399, sec. 3): a wall
    particle at distance r < r0 pushes a fluid particle with the Lennard-Jones-type force per
    unit mass f = D ((r0/r)^p1 - (r0/r)^p2) x_fw / r^2; the walls take no part in the SPH sums
    (density, pressure, viscosity): free slip, no kernel support behind the wall."""
    if p["p1"] <= p["p2"]:
        raise SceneError(S.path, "effects.walls.p1", f"p1 = {p['p1']:g} must exceed p2 = {p['p2']:g} "
                         "(repulsion at short range)")
    S.walls_in = False
    D, r0, p1, p2 = p["D"], p["r0"] * S.dx0, p["p1"], p["p2"]

    def apply(S):
        r2 = S.wr ** 2
        near = S.wr < r0
        q = r0 / np.where(near, S.wr, r0)
        c = np.where(near, D * (q ** p1 - q ** p2) / np.where(near, r2, 1.0), 0.0)
        sg = np.where(S.is_fluid[S.wi], 1.0, -1.0)  # wdx = x_i - x_j points from j to i
        f = S.is_fluid[S.wi]
        fluid = np.where(f, S.wi, S.wj)
        for k in range(S.d):
            S.a[:, k] += np.bincount(fluid, sg * c * S.wdx[:, k], S.n)
    return dict(apply=apply, fast=dict(wcode=1, D=D, r0=r0, p1=p1, p2=p2))


def repulsive_limit(p, scene):
    """Pre-flight of the repulsive walls: their force linearised about r0 is a spring of
    omega_w^2 = (p1 - p2) D / r0^2; dt < 0.5 / omega_w (a quarter of Verlet's 2 / omega)."""
    r0 = p["r0"] * scene.geometry["dx"]
    w = np.sqrt(max(p["p1"] - p["p2"], 0.0) * p["D"]) / r0
    return {"wall": (0.5 / w, "repulsive walls: dt < 0.5 / omega_w, omega_w^2 = (p1 - p2) D / r0^2 "
                     "(Monaghan 1994 force linearised about r0)")}


# pre-flight time-step limits a model owns: (effect, model) -> fn(params, scene) -> {name: (bound, reason)}
LIMITS = {("walls", "repulsive"): repulsive_limit}
# what a model needs of the rest of the scene, checked in pre-flight
REQUIRES = {("density", "continuity_half_step"): {"time.integrator": ("velocity_verlet",)},
            ("transport", "adami2013"): {"time.integrator": ("velocity_verlet",)}}


# --- forces (stage "force") ------------------------------------------------------------------

@fx.term(M, "pressure", "symmetric", stage="force", needs=("pairs",))
def symmetric_pressure(p, S):
    """Momentum-conserving pressure gradient (Monaghan 1992, eq. 3.4):
    a_i = - sum_j m_j (p_i / rho_i^2 + p_j / rho_j^2) grad_i W_ij."""
    def apply(S):
        q = S.p / S.rho**2
        f = (q[S.i] + q[S.j])[:, None] * S.gW
        S.a -= scatter(S, S.m[S.j, None] * f, -S.m[S.i, None] * f)
    return dict(apply=apply, fast=dict(pcode=K.P_SYMMETRIC))


@fx.term(M, "pressure", "chapter", stage="force", needs=("pairs",))
def chapter_pressure(p, S):
    """The chapter's gradient, eq. (10.9): grad p_i = sum_j (m_j / rho_j) p_j grad_i W_ij and
    a_i = -grad p_i / rho_i. Not antisymmetric in i, j: momentum is not conserved exactly."""
    def apply(S):
        vp = S.m * S.p / S.rho
        gp = scatter(S, vp[S.j, None] * S.gW, -vp[S.i, None] * S.gW)
        S.a -= gp / S.rho[:, None]
    return dict(apply=apply, fast=dict(pcode=K.P_CHAPTER))


@fx.term(M, "pressure", "adami", stage="force", needs=("pairs",))
def adami_pressure(p, S):
    """Volume-weighted pressure force with the density-weighted inter-particle pressure of
    Adami, Hu & Adams 2013 (J. Comput. Phys. 241:292, eqs. 7-8; Hu & Adams 2006):
    a_i = -(1/m_i) sum_j (V_i^2 + V_j^2) p~_ij grad_i W_ij, V = m / rho,
    p~_ij = (rho_j p_i + rho_i p_j) / (rho_i + rho_j). Momentum-conserving."""
    def apply(S):
        V = S.m / S.rho
        w2 = V[S.i] ** 2 + V[S.j] ** 2
        pt = (S.rho[S.j] * S.p[S.i] + S.rho[S.i] * S.p[S.j]) / (S.rho[S.i] + S.rho[S.j])
        f = (w2 * pt)[:, None] * S.gW
        S.a -= scatter(S, f / S.m[S.i, None], -f / S.m[S.j, None])
    return dict(apply=apply, fast=dict(pcode=K.P_ADAMI))


NU = {"nu": positive("kinematic viscosity nu, m^2/s")}


@fx.term(M, "viscosity", "morris", stage="force", needs=("pairs",), params=dict(NU))
def morris_viscosity(p, S):
    """Morris, Fox & Zhu 1997 (J. Comput. Phys. 136:214, eq. 8): a_i = sum_j m_j (mu_i + mu_j)
    / (rho_i rho_j) (x_ij . grad_i W_ij) / (r_ij^2 + 0.01 h^2) v_ij, mu = rho nu."""
    nu = p["nu"]

    def apply(S):
        mu = S.rho * nu
        k = (mu[S.i] + mu[S.j]) / (S.rho[S.i] * S.rho[S.j]) * (S.dx * S.gW).sum(1) \
            / (S.r**2 + 0.01 * S.h**2)
        f = k[:, None] * (S.vv[S.i] - S.vv[S.j])
        S.a += scatter(S, S.m[S.j, None] * f, -S.m[S.i, None] * f)
    return dict(apply=apply, fast=dict(vcode=K.V_MORRIS, nu=nu))


@fx.term(M, "viscosity", "laplacian", stage="force", needs=("pairs",),
         params=dict(NU, kernel=Field("str", "viscosity", "kernel whose Laplacian is used",
                                      ("viscosity", "same"))))
def laplacian_viscosity(p, S):
    """The chapter's viscous term, eq. (10.11): mu lap v_i = mu sum_j (m_j / rho_j)
    (v_j - v_i) lap W_ij, with Mueller et al. 2003's viscosity-kernel Laplacian (scaled to the
    same support) or the smoothing kernel's own; a_i = mu lap v_i / rho_i, mu = rho0 nu."""
    from .smoothing import get
    nu = p["nu"]
    lap_kernel = get("viscosity") if p["kernel"] == "viscosity" else S.kernel

    def apply(S):
        H = S.kernel.support * S.h if p["kernel"] == "viscosity" else S.h
        L = lap_kernel.lap(S.r, H, S.d)
        f = (nu * S.rho0 * L / (S.rho[S.i] * S.rho[S.j]))[:, None] * (S.vv[S.j] - S.vv[S.i])
        S.a += scatter(S, S.m[S.j, None] * f, -S.m[S.i, None] * f)
    mueller = p["kernel"] == "viscosity"
    code = K.KERNEL_CODE[lap_kernel.name]
    scale = lap_kernel.lap_sigma[S.d] if mueller else lap_kernel.sigma[S.d]
    H = S.kernel.support * S.h if mueller else S.h
    return dict(apply=apply, fast=dict(vcode=K.V_LAPLACIAN, nu=nu, lap_code=code, lap_scale=scale, lap_H=H))


@fx.term(M, "viscosity", "artificial", stage="force", needs=("pairs",),
         params={"alpha": positive("Monaghan's alpha (dimensionless)")})
def artificial_viscosity(p, S):
    """Monaghan 1992 (eq. 4.1) artificial viscosity, approaching pairs only:
    Pi_ij = -alpha c0 h mu_ij / rho_ij, mu_ij = h v_ij . x_ij / (r^2 + 0.01 h^2),
    a_i = -sum_j m_j Pi_ij grad_i W_ij; effective nu = alpha h c0 / 8 in 2D."""
    alpha = p["alpha"]

    def apply(S):
        vx = ((S.vv[S.i] - S.vv[S.j]) * S.dx).sum(1)
        k = np.flatnonzero(vx < 0)
        i, j = S.i[k], S.j[k]
        mu = S.h * vx[k] / (S.r[k] ** 2 + 0.01 * S.h**2)
        pi = -alpha * S.c0 * mu / (0.5 * (S.rho[i] + S.rho[j]))
        f = pi[:, None] * S.gW[k]
        out = np.zeros_like(S.a)
        S.a -= _scatter(i, j, S.m[j, None] * f, -S.m[i, None] * f, out)
    return dict(apply=apply, fast=dict(vcode=K.V_ARTIFICIAL, alpha=alpha))


@fx.term(M, "gravity", "uniform", stage="force",
         params={"gx": Field("float", 0.0, "body acceleration along x, m/s^2"),
                 "gy": Field("float", -9.81, "body acceleration along y (up), m/s^2"),
                 "gz": Field("float", 0.0, "3D: body acceleration along z, m/s^2")})
def gravity(p, S):
    """Uniform body acceleration g (gravity, or the driving force per mass of Poiseuille flow)."""
    g = S.g

    def apply(S):  # column by column: an (N, 2) += (2,) broadcast is ~4x slower
        for k in range(S.d):
            S.a[:, k] += g[k]
    return dict(apply=apply, g=g)


@fx.term(M, "tensile", "artificial_stress", stage="force", needs=("pairs",),
         params={"epsilon": positive("stress factor epsilon", 0.2),
                 "n": positive("exponent n of f = W(r) / W(dx)", 4.0)})
def artificial_stress(p, S):
    """Monaghan 2000 (J. Comput. Phys. 159:290) artificial stress against the tensile
    instability, fluid form of Gray, Monaghan & Swift 2001 (CMAME 190:6641):
    a_i -= sum_j m_j (R_i + R_j) f_ij^n grad_i W_ij, R = epsilon |p| / rho^2 where p < 0
    (else 0), f_ij = W(r_ij) / W(dx): a short-range repulsion only between particles in tension."""
    eps, n = p["epsilon"], p["n"]

    def apply(S):
        R = np.where(S.p < 0, eps * np.abs(S.p) / S.rho**2, 0.0)
        f = (S.W / S.w_dx) ** n
        F = ((R[S.i] + R[S.j]) * f)[:, None] * S.gW
        S.a -= scatter(S, S.m[S.j, None] * F, -S.m[S.i, None] * F)
    return dict(apply=apply, fast=dict(tcode=1, eps=eps, tn=n))


@fx.term(M, "transport", "adami2013", stage="force", needs=("pairs",),
         params={"p_background": positive("background pressure p_b of the transport velocity, Pa "
                                          "(Adami et al.: p_b = rho0 c0^2)")})
def transport_velocity(p, S):
    """Transport-velocity formulation of Adami, Hu & Adams 2013 (J. Comput. Phys. 241:292,
    eqs. 10-14): particles move with v~ = v + dt (dv/dt - grad p_b / rho), the constant
    background pressure p_b pulling them toward a uniform distribution, with
    grad p_b / rho -> (p_b/m_i) sum_j (V_i^2 + V_j^2) grad_i W_ij, and the momentum equation
    gains the divergence of A = rho v (v~ - v): (1/m_i) sum_j (V_i^2 + V_j^2) (A_i + A_j)/2 .
    grad_i W_ij. With velocity Verlet (kick-drift-kick, their eq. 14) the carried velocity is
    the transport velocity w = v + dt/2 a~ (the drift is x += dt v~(n+1/2)); `split` recovers
    v = w - dt/2 a~(n) and `returned` hands back a + a~(n+1) - a~(n), so that the kicks of w
    carry v's and the last a~ (docs/sph.md)."""
    if S.integrator != "velocity_verlet":
        raise SceneError(S.path, "time.integrator", "the transport velocity is formulated for "
                         "velocity Verlet (Adami et al. 2013, eq. 14)", ("velocity_verlet",))
    pb = p["p_background"]
    S.at_prev = np.zeros((S.nf, 2))

    def split(S, w):
        """The momentum velocity v (Nf, 2) from the carried w; keeps v~ = w in S.vt."""
        S.vt = w
        return w - 0.5 * S.dt * S.at_prev

    def prepare(S):
        """A = rho v (v~ - v) (N, 2, 2) with this step's density (zero on walls)."""
        v = S.v[: S.nf]
        S.A = np.zeros((S.n, 2, 2))
        S.A[: S.nf] = S.rho[: S.nf, None, None] * v[:, :, None] * (S.vt - v)[:, None, :]

    def returned(S, a):
        at = S.at[: S.nf]
        out = a + at - S.at_prev
        S.at_prev = at.copy()
        return out

    def apply(S):
        prepare(S)
        V = S.m / S.rho
        w2 = V[S.i] ** 2 + V[S.j] ** 2
        Abar = 0.5 * (S.A[S.i] + S.A[S.j])
        f = w2[:, None] * np.einsum("pab,pb->pa", Abar, S.gW)
        S.a += scatter(S, f / S.m[S.i, None], -f / S.m[S.j, None])
        g = (pb * w2)[:, None] * S.gW
        S.at -= scatter(S, g / S.m[S.i, None], -g / S.m[S.j, None])
    return dict(apply=apply, fast=dict(transport=True, pb=pb), prepare=prepare, split=split, returned=returned)


# the pair models with a compiled loop (their `fast` part: reference/sph/kernels.py, fast.py);
# pre-flight refuses a pair model without one under time.implementation = "numba"
COMPILED = {(e, m): True for e, m in [
    ("density", "summation"), ("density", "continuity"), ("density", "continuity_half_step"),
    ("diffusion", "delta_sph"),
    ("walls", "dummy"), ("walls", "fixed"), ("walls", "repulsive"),
    ("pressure", "symmetric"), ("pressure", "chapter"), ("pressure", "adami"),
    ("viscosity", "morris"), ("viscosity", "laplacian"), ("viscosity", "artificial"),
    ("tensile", "artificial_stress"), ("transport", "adami2013")]}
