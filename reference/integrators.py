"""Time integrators of the chapter, section 10.2.2, and a guarded stepping loop.

Each integrator is `step(c, accel, h) -> Carry` over a `Carry` (x, v, a, x_prev), with
`accel(x, v) -> a` and arrays of shape (N, d). One force evaluation per step.
Stability on x'' = -w^2 x (Hairer, Lubich & Wanner 2003, Acta Numerica 12:399): explicit
Euler grows for every h; the other three are bounded iff h w < 2.
"""
from __future__ import annotations

import time as _time
from typing import Callable, NamedTuple

import numpy as np

from .trajectory import Diverged


class Carry(NamedTuple):
    x: np.ndarray
    v: np.ndarray
    a: np.ndarray
    x_prev: np.ndarray | None = None


def explicit_euler(c: Carry, accel, h: float) -> Carry:
    """Explicit (forward) Euler, eq. (10.12): x and v both advance with the old values."""
    x = c.x + h * c.v
    v = c.v + h * c.a
    return Carry(x, v, accel(x, v))


def semi_implicit_euler(c: Carry, accel, h: float) -> Carry:
    """Semi-implicit (symplectic) Euler, eq. (10.13): the position uses the new velocity."""
    v = c.v + h * c.a
    x = c.x + h * v
    return Carry(x, v, accel(x, v))


def position_verlet(c: Carry, accel, h: float) -> Carry:
    """Position (Stormer) Verlet, eq. (10.16): x(t+h) = 2x(t) - x(t-h) + h^2 a(t).

    Velocity is not part of the scheme; it is reconstructed to second order as
    (x(t+h) - x(t))/h + h a(t+h)/2 (forces that need v see the first-order difference).
    """
    x = 2.0 * c.x - c.x_prev + h * h * c.a
    v_backward = (x - c.x) / h
    a = accel(x, v_backward)
    return Carry(x, v_backward + 0.5 * h * a, a, c.x)


def velocity_verlet(c: Carry, accel, h: float) -> Carry:
    """Velocity Verlet, eq. (10.19), kick-drift-kick.

    Velocity-dependent forces at t+h see the half-step velocity v(t+h/2), as LAMMPS's
    fix nve does: damping is then first order in h (see LAMMPS-NOTES.md).
    """
    v_half = c.v + 0.5 * h * c.a
    x = c.x + h * v_half
    a = accel(x, v_half)
    return Carry(x, v_half + 0.5 * h * a, a)


def _start(x0, v0, accel, h, name) -> Carry:
    a0 = accel(x0, v0)
    # eq. (10.15): the backward Taylor step seeds position Verlet's x(t-h).
    x_prev = x0 - h * v0 + 0.5 * h * h * a0 if name == "position_verlet" else None
    return Carry(x0.copy(), v0.copy(), a0, x_prev)


INTEGRATORS: dict[str, Callable] = {
    "explicit_euler": explicit_euler,
    "semi_implicit_euler": semi_implicit_euler,
    "position_verlet": position_verlet,
    "velocity_verlet": velocity_verlet,
}
EQUATION = {"explicit_euler": "10.12", "semi_implicit_euler": "10.13",
            "position_verlet": "10.16", "velocity_verlet": "10.19"}
ORDER = {"explicit_euler": 1, "semi_implicit_euler": 1, "position_verlet": 2, "velocity_verlet": 2}
# Largest stable h*w_max on an undamped linear oscillator; 0 = unstable for every h.
STABLE_H_OMEGA = {"explicit_euler": 0.0, "semi_implicit_euler": 2.0,
                  "position_verlet": 2.0, "velocity_verlet": 2.0}


def integrate(x0, v0, accel, energy, h: float, n_steps: int, integrator: str,
              sample_every: int = 1, blowup: float = 1e6, check_every: int = 64):
    """Run `n_steps` of `integrator` from (x0, v0); sample every `sample_every` steps and last.

    Raises Diverged when the state turns non-finite or |E| exceeds blowup * max(|E0|, tiny).
    Returns (t (S,), x (S,N,d), v (S,N,d), energy (S,), run seconds).
    """
    step = INTEGRATORS[integrator]
    t0 = _time.perf_counter()
    c = _start(np.asarray(x0, float), np.asarray(v0, float), accel, h, integrator)
    e0 = float(energy(c.x, c.v))
    limit = blowup * max(abs(e0), 1e-300)
    idx = sorted(set(range(0, n_steps + 1, sample_every)) | {n_steps})
    xs = np.empty((len(idx),) + c.x.shape)
    vs = np.empty_like(xs)
    xs[0], vs[0], k = c.x, c.v, 1
    for n in range(1, n_steps + 1):
        c = step(c, accel, h)
        if k < len(idx) and n == idx[k]:
            xs[k], vs[k], k = c.x, c.v, k + 1
        if n % check_every == 0 or n == n_steps:
            _guard(c, energy, limit, n, n * h)
    es = np.asarray(energy(xs, vs), float)
    return np.asarray(idx, float) * h, xs, vs, es, _time.perf_counter() - t0


def _guard(c: Carry, energy, limit, n, t):
    if not (np.isfinite(c.x).all() and np.isfinite(c.v).all()):
        raise Diverged(n, t, "non-finite positions or velocities")
    e = float(energy(c.x, c.v))
    if not np.isfinite(e) or abs(e) > limit:
        raise Diverged(n, t, f"energy blow-up: |E| = {abs(e):.3g} > limit {limit:.3g}")
