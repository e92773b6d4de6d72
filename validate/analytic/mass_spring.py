"""Reference solutions for the mass-spring chain.

Harmonic and damped oscillator: any mechanics text (x'' + 2 gamma x' + w0^2 x = 0).
Chain dispersion w = 2 sqrt(k/m) |sin(qa/2)|, long-wave speed a sqrt(k/m), dt_crit = sqrt(m/k)
for velocity Verlet (w_max = 2 sqrt(k/m), h w_max < 2): Hairer, Lubich & Wanner 2003,
Acta Numerica 12:399 (../shared/REFERENCES.md). Explicit Euler on x'' = -w^2 x multiplies the
energy by exactly 1 + h^2 w^2 each step (|1 + i h w|^2).
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from reference import mass_spring as ms
from . import SOLUTIONS, VALUES


def _k(scene, effect, model):
    eff = scene.effects.get(effect)
    if eff is None or eff.model != model:
        raise ValueError(f"{scene.path}: this reference needs [effects.{effect}] model = '{model}'")
    return eff.params


@SOLUTIONS.register("harmonic_oscillator")
def harmonic_oscillator(scene, t):
    """x(t) of masses on linear tethers, optionally with linear damping (underdamped)."""
    chain = ms.Chain(scene.geometry)
    x0, v0 = ms.initial_state(scene, chain)
    k, m = _k(scene, "tether", "linear")["k"], scene.geometry["mass"]
    gamma = scene.effects["damping"].params["c"] / (2 * m) if "damping" in scene.effects else 0.0
    wd = np.sqrt(k / m - gamma**2)
    u0, t = x0 - chain.rest, np.asarray(t)[:, None, None]
    b = (v0 + gamma * u0) / wd
    return chain.rest + np.exp(-gamma * t) * (u0 * np.cos(wd * t) + b * np.sin(wd * t))


@SOLUTIONS.register("solve_ivp")
def tight_ivp(scene, t):
    """The scene's own equations of motion by DOP853 at rtol 1e-12: a tight numerical reference."""
    chain, _, accel, _ = ms.build(scene)
    x0, v0 = ms.initial_state(scene, chain)
    n = chain.n

    def rhs(_, y):
        x, v = y[:n, None], y[n:, None]
        return np.concatenate([v[:, 0], accel(x, v)[:, 0]])

    scale = max(np.abs(x0 - chain.rest).max(), 1e-12)
    sol = solve_ivp(rhs, (0.0, float(t[-1])), np.concatenate([x0[:, 0], v0[:, 0]]), method="DOP853",
                    t_eval=t, rtol=1e-12, atol=1e-14 * scale)
    return sol.y[:n].T[:, :, None]


@SOLUTIONS.register("hanging_chain_static")
def hanging_chain_static(scene, t):
    """Static equilibrium of a fixed_free chain under gravity: the spring above mass j carries
    the weight of masses j..N-1, so u_j = sum_{i<=j} (N - i) m g / k (direction-signed)."""
    chain = ms.Chain(scene.geometry)
    g = scene.effects["gravity"].params
    k, m, n = _k(scene, "spring", "linear")["k"], scene.geometry["mass"], chain.n
    u = np.cumsum((n - np.arange(n)) * m * g["g"] * g["direction"] / k)
    return np.broadcast_to(chain.rest[:, 0] + u, (len(t), n))[..., None]


@VALUES.register("chain_sound_speed")
def chain_sound_speed(scene) -> float:
    """Long-wave sound speed a sqrt(k/m), m/s."""
    return scene.geometry["spacing"] * np.sqrt(_k(scene, "spring", "linear")["k"] / scene.geometry["mass"])


@VALUES.register("chain_dt_crit")
def chain_dt_crit(scene) -> float:
    """Verlet / symplectic-Euler limit sqrt(m/k) of a periodic chain with an even N, s."""
    return float(np.sqrt(scene.geometry["mass"] / _k(scene, "spring", "linear")["k"]))


@VALUES.register("euler_energy_growth")
def euler_energy_growth(scene) -> float:
    """(1 + h^2 w^2)^n: exact energy factor of explicit Euler on a harmonic oscillator."""
    w2 = _k(scene, "tether", "linear")["k"] / scene.geometry["mass"]
    n = max(1, int(round(scene.time["t_end"] / scene.time["dt"])))
    return float((1 + scene.time["dt"] ** 2 * w2) ** n)
