"""Time integrators of the chapter, section 10.2.2, and the one guarded stepping loop.

Each integrator is `step(c, accel, h) -> Carry` over a `Carry` (x, v, a, x_prev), with
`accel(x, v) -> a` and arrays of shape (N, d). One force evaluation per step.
Stability on x'' = -w^2 x (Hairer, Lubich & Wanner 2003, Acta Numerica 12:399): explicit
Euler grows for every h; the other three are bounded iff h w < 2.
"""
from __future__ import annotations

import time as _time
from dataclasses import replace
from typing import Callable, NamedTuple

import numpy as np

from .schema import Field, positive, step_count  # noqa: F401 (step_count: re-exported for the engines)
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
    fix nve does: damping is then first order in h (see docs/lammps.md).
    """
    v_half = c.v + 0.5 * h * c.a
    x = c.x + h * v_half
    a = accel(x, v_half)
    return Carry(x, v_half + 0.5 * h * a, a)


def start(x0, v0, accel, h, name) -> Carry:
    """The carry at t = 0: one force evaluation; position Verlet also gets x(t - h)."""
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


# The [time] fields shared by the methods, declared once: a method's schema takes the ones it
# has with time_fields() and adds its own. Units are the method's (s; tau in md).
TIME: dict[str, Field] = {
    "integrator": Field("str", "velocity_verlet", "time integrator (reference/integrators.py)", tuple(INTEGRATORS)),
    "dt": positive("time step h (s; tau in md)"),
    "t_end": positive("end time (s; tau in md); the run takes round(t_end / dt) steps, at least one"),
    "sample_every": Field("int", 1, "steps between samples (a stride; the last step is always sampled)", low=0),
    "samples": Field("int", 20, "number of sample intervals over t_end (a count, for a dt = 'auto' that the "
                     "pre-flight chooses)", low=0),
    "blowup": Field("float", 1e6, "divergence when |E| exceeds blowup times its scale (max(|E0|, a floor))", low=1.0),
    "implementation": Field("str", "numba", "numba: the compiled loops; numpy: the array statement of the "
                            "method, the readable specification; the two agree to round-off", ("numba", "numpy")),
}
AUTO_DT = Field("value", "auto", "time step (s), or 'auto': chosen by the pre-flight below its stability "
                "bound (the method's docs say how)", ("auto",), low=0.0)


def time_fields(*names: str, **defaults) -> dict[str, Field]:
    """The shared [time] fields `names` (keys of TIME, in that order), each with its one doc and
    bounds; a keyword sets a method's own default (dt="auto" takes AUTO_DT, the number or 'auto')."""
    out = {}
    for name in names:
        field = AUTO_DT if name == "dt" and defaults.get("dt") == "auto" else TIME[name]
        out[name] = replace(field, default=defaults[name]) if name in defaults else field
    return out


def sample_steps(n_steps: int, every: int) -> np.ndarray:
    """Sampled step numbers: 0, every, 2 every, ... and always the last step n_steps."""
    idx = np.arange(0, n_steps + 1, max(1, every), dtype=np.int64)
    return idx if idx[-1] == n_steps else np.append(idx, n_steps)


def n_samples(n_steps: int, every: int) -> int:
    """len(sample_steps(n_steps, every)) without building it (for the resource pre-flight)."""
    every = max(1, every)
    return n_steps // every + 1 + (n_steps % every != 0)


def check_sampling(scene, n_steps: float, key: str = "time.sample_every", steps_from: str = "time.t_end / time.dt"):
    """SceneError when the sampling asks for more than the run has (n_steps steps): a
    `time.sample_every` above n_steps keeps only the first and the last state (a check would
    measure almost nothing), `time.samples` above it cannot be honoured (fewer samples). Called
    by the methods' resource estimates, so every run (each sweep level too) is refused before
    anything is built."""
    from .schema import SceneError
    asked = scene.time[key.partition(".")[2]]
    if asked and n_steps > 0 and asked > n_steps:  # a run of 0 steps keeps its one state
        what = ("only the first and the last state would be sampled" if key.endswith("sample_every") else
                f"at most {n_steps:.0f} sample intervals fit")
        raise SceneError(scene.path, key, f"{key} = {asked} exceeds the run's {n_steps:.0f} steps ({steps_from}): "
                         f"{what}; lower {key} or lengthen the run")


def samples_note(scene, n_steps: int) -> list:
    """For the methods that take a number of sample intervals (time.samples, sampled every
    n_steps // samples steps): above the run's n_steps every step is sampled, fewer than asked.
    A scan of dt meets this by design (one samples value for every probe), so it is said in the
    run's notes (a pre-flight warning), not refused."""
    from .preflight import Limit
    asked = scene.time["samples"]
    if asked <= n_steps:
        return []
    return [Limit("time.samples", asked, n_steps, f"time.samples = {asked} exceeds the run's {n_steps} steps: "
                  f"every step is sampled ({n_steps + 1} states, not {asked + 1})", refuse=False)]


def run(c: Carry, accel, h: float, n_steps: int, integrator: str, *, sample=None, every: int = 1,
        guard=None, check_every: int = 16, offset: int = 0):
    """The one stepping loop: advance the carry `c` by n_steps of `integrator`.

    sample(k, n, c) is called at the k-th sampled step n of sample_steps(n_steps, every)
    (k >= 1: step 0 is the caller's). Every check_every steps and at the last, the state must
    be finite and guard(n, c), when given, may raise Diverged (energy blow-up, speed limit).
    offset: steps already taken (a loop run in chunks), added to the step numbers reported.
    integrator: a name of INTEGRATORS, or a step function step(c, accel, h) -> Carry of the
    same form (a method's own scheme, e.g. the rigid-body velocity Verlet of reference/dem/rigid.py).
    Returns (carry, run seconds).
    """
    step = integrator if callable(integrator) else INTEGRATORS[integrator]
    idx = sample_steps(n_steps, every)
    t0, k = _time.perf_counter(), 1
    for n in range(1, n_steps + 1):
        c = step(c, accel, h)
        if k < len(idx) and n == idx[k]:
            if sample is not None:
                sample(k, n, c)
            k += 1
        if n % check_every == 0 or n == n_steps:
            if not (np.isfinite(c.x).all() and np.isfinite(c.v).all()):
                raise Diverged(offset + n, (offset + n) * h, "non-finite positions or velocities")
            if guard is not None:
                guard(offset + n, c)
    return c, _time.perf_counter() - t0


def energy_guard(energy, e0: float, blowup: float, h: float, scale: float = 1e-300):
    """guard(n, c) for run(): Diverged when E is non-finite or |E| > blowup * max(|E0|, scale);
    Diverged at step 0 when E0 itself is not finite (an initial state whose energy overflows)."""
    if not np.isfinite(e0):
        raise Diverged(0, 0.0, f"the initial energy is not finite (E0 = {e0!r}): the initial state "
                       "overflows a float (positions, velocities or amplitude too large)")
    limit = blowup * max(abs(e0), scale)

    def guard(n, c):
        e = float(energy(c.x, c.v))
        if not np.isfinite(e):
            raise Diverged(n, n * h, f"non-finite energy (E = {e!r})")
        if abs(e) > limit:
            raise Diverged(n, n * h, f"energy blow-up: |E| = {abs(e):.3g} > limit {limit:.3g}")
    return guard


def integrate(x0, v0, accel, energy, h: float, n_steps: int, integrator: str,
              sample_every: int = 1, blowup: float = 1e6, check_every: int = 64):
    """Run `n_steps` of `integrator` from (x0, v0); sample every `sample_every` steps and last.

    Raises Diverged when the state turns non-finite or |E| exceeds blowup * max(|E0|, tiny).
    Returns (t (S,), x (S,N,d), v (S,N,d), energy (S,), run seconds).
    """
    t0 = _time.perf_counter()
    c = start(np.asarray(x0, float), np.asarray(v0, float), accel, h, integrator)
    idx = sample_steps(n_steps, sample_every)
    xs = np.empty((len(idx),) + c.x.shape)
    vs = np.empty_like(xs)
    xs[0], vs[0] = c.x, c.v

    def sample(k, n, c):
        xs[k], vs[k] = c.x, c.v
    c, _ = run(c, accel, h, n_steps, integrator, sample=sample, every=sample_every,
               guard=energy_guard(energy, float(energy(c.x, c.v)), blowup, h=h), check_every=check_every)
    es = np.asarray(energy(xs, vs), float)
    return idx.astype(float) * h, xs, vs, es, _time.perf_counter() - t0
