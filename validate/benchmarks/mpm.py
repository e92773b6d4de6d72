"""MPM throughput: particle-steps per second, the reference's numba transfers against the Taichi
MLS-MPM peer (validate/adapters/taichi_mpm.py) on the same scene, the same thread count (one; the
reference's kernels are serial) and float64, measured in one run (interleaved rounds, the median of
the rounds' ratios; stepping only: Taichi's compile, its fields' to_numpy kernels included, and the
reference's first, compiling step are excluded).

Scenes: a 2D neo-Hookean block falling onto a slip floor (mpm88's set-up: MLS, quadratic B-splines,
2 x 2 points per cell, about 1e5 points in the full mode) and the dam break of cases/mpm/dam_break.toml
at a/40 (12800 points)."""
from __future__ import annotations

import os
import platform

import numpy as np

from partival.reference import mpm
from partival.validate import cases
from . import benchmark


def block_scene(dx, steps):
    s = cases.load("mpm.cross_engine")
    dt = 0.5 * mpm.cfl_bound(s.override({"geometry.dx": dx}))
    return s.override({
        "geometry.dx": dx, "geometry.bodies": [{"kind": "box", "lo": [0.25, 0.25], "hi": [0.75, 0.75],
                                                "velocity": [0.0, -1.0]}],
        "effects.gravity": {"model": "uniform", "gy": -9.81},
        "effects.walls": {"model": "slip", "sides": ["left", "right", "bottom", "top"]},
        "time.dt": dt, "time.t_end": steps * dt, "time.samples": 1})


def dam_scene(dx, steps):
    s = cases.load("mpm.dam_break").override({"geometry.dx": dx})
    dt = 0.5 * mpm.cfl_bound(s)
    return s.override({"time.dt": dt, "time.t_end": steps * dt, "time.samples": 1})


SCENES = {"block": block_scene, "dam": dam_scene}


def _reference_steps(kind, dx, steps, warm):
    """In the child: (wall, CPU) seconds and the meta of the reference's stepping of SCENES[kind](dx,
    steps) (warm: a one-step run first, which compiles or loads the numba cache)."""
    s = SCENES[kind](dx, steps)
    if warm:
        mpm.simulate(s.override({"time.t_end": s.time["dt"]}))
    m = mpm.simulate(s).meta
    return m["run_s"], m["run_cpu_s"], dict(n_particles=m["n_particles"], steps=m["steps"])


CHILD = "bench_reference"


def _reference(key, s):
    """_reference_steps in a kept child of its own session, as Taichi runs in one: with the kernel's
    autogroup scheduling (Linux's default) each session gets an equal share of a loaded machine, so
    a reference timed in the benchmark's process, whose session may hold other busy processes (the
    report's workers), got a smaller share than the peer's fresh session. A Scene does not pickle:
    the child builds it again from its key (kind, dx, steps)."""
    from partival.validate.adapters.child import run_isolated
    return run_isolated(_reference_steps, *key, False, keep=CHILD)


def _taichi(key, s):
    """(wall, CPU) seconds of Taichi's stepping (its compile excluded, in the child)."""
    from partival.validate.adapters import taichi_mpm
    out = taichi_mpm.run_taichi(s)[2]
    return out["run_s"], out["run_cpu_s"], out


def _rounds(key, repeats, peer: bool):
    """{engine: [(wall, cpu), ...]}: the reference and Taichi interleaved in rounds, every other
    round in the reverse order, so that a change of the shared machine's load hits both alike."""
    from partival.validate.adapters.child import run_isolated
    s = SCENES[key[0]](*key[1:])
    run_isolated(_reference_steps, key[0], key[1], 1, True, keep=CHILD)  # compile / load the cache
    fns = [("reference", _reference)] + ([("taichi", _taichi)] if peer else [])
    runs, last = {k: [] for k, _ in fns}, {}
    for k in range(repeats):
        for name, fn in fns[::-1] if k % 2 else fns:
            wall, cpu, last[name] = fn(key, s)
            runs[name].append((wall, cpu))
    return runs, last


def _paired(runs, i) -> float:
    """The median over the rounds of each round's reference / Taichi throughput (i: 0 wall, 1 CPU):
    the two runs of a round are seconds apart, so a load change between rounds cancels."""
    return float(np.median([t[i] / r[i] for r, t in zip(runs["reference"], runs["taichi"])]))


def _scene_row(name, key, repeats, reason, notes) -> dict:
    """One scene's row: medians, and the paired ratios when Taichi is there (reason None)."""
    runs, last = _rounds(key, repeats, reason is None)
    N, n = last["reference"]["n_particles"], last["reference"]["steps"]
    ref_s = float(np.median([r[0] for r in runs["reference"]]))
    row = dict(scene=name, particles=N, steps=n, reference_s=ref_s, reference_rate=N * n / ref_s,
               taichi_s=None, taichi_rate=None, reference_over_taichi=None, cpu_reference_over_taichi=None,
               ratio=None)
    if reason is None:
        t_s = float(np.median([r[0] for r in runs["taichi"]]))
        row.update(taichi_s=t_s, taichi_rate=N * int(last["taichi"]["steps"][-1]) / t_s,
                   cpu_reference_over_taichi=_paired(runs, 1))
        row["reference_over_taichi"] = row["ratio"] = _paired(runs, 0)
        notes.append(f"{name}: reference / Taichi in each round: wall " + ", ".join(
            f"{t[0] / r[0]:.2f}" for r, t in zip(runs["reference"], runs["taichi"])) + "; CPU " + ", ".join(
            f"{t[1] / r[1]:.2f}" for r, t in zip(runs["reference"], runs["taichi"])))
    return row


@benchmark("mpm", "MPM: particle-steps per second, reference (numba) vs Taichi MLS-MPM, 1 thread, f64")
def mpm_throughput(quick: bool = False) -> dict:
    from partival.validate.adapters import taichi_mpm
    from partival.validate.adapters.child import discard
    repeats = 1 if quick else 3  # interleaved rounds; the ratio (1.7-2.4 in every report) is far from 1
    steps = 10 if quick else 50
    scenes = [("elastic block (neo-Hookean, MLS)", ("block", 1 / 80 if quick else 1 / 320, steps)),
              ("dam break (Tait fluid, MLS)", ("dam", 1 / 15 if quick else 1 / 40, steps))]
    rows, notes = [], []
    reason = taichi_mpm.available()
    try:
        for name, key in scenes:
            rows.append(_scene_row(name, key, repeats, reason, notes))
    finally:
        discard(CHILD)
    if reason:
        notes.append(f"Taichi n/a: {reason}")
    notes += [f"{'quick' if quick else 'full'} mode: {steps} steps, {repeats} interleaved rounds; reference_s, "
              "taichi_s: medians; reference_over_taichi: the median of the rounds' reference / Taichi throughput "
              "(above 1: the reference is faster; target >= 1), cpu_reference_over_taichi the same from CPU "
              "seconds (robust to other processes on the machine); `ratio`: reference_over_taichi's old key",
              f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores "
              f"(shared; load {os.getloadavg()[0]:.2f})",
              "same scene, transfer, material, dt and float64; Taichi's 1 thread: cpu_max_num_threads = 1; "
              "Taichi's compile, its fields' to_numpy compile included, is outside its timing"]
    return {"columns": ["scene", "particles", "steps", "reference_s", "reference_rate", "taichi_s", "taichi_rate",
                        "reference_over_taichi", "cpu_reference_over_taichi", "ratio"], "rows": rows, "notes": notes}
