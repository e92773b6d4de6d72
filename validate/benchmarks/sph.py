"""SPH throughput: particle-steps per second on the dam break (cases/sph/dam_break.toml) at about
1e4 and 1e5 fluid particles, the reference (the compiled binned pair loops), PySPH and LAMMPS
measured in one run on one thread each, their repeats interleaved in rounds (reference, PySPH,
LAMMPS, then the reverse order, ...) so that a burst of load on the shared machine hits every
engine alike. Stepping only: setup, code generation, the first neighbour build and force
evaluation are excluded (the reference's time is that of its run less that of a one-step run of
the same scene in the same round; LAMMPS's a `run N pre no post no` after 10 warm-up steps);
the first round is a warm-up. LAMMPS reads its particles from one data file written once per
size (the translator's read_data; a create_atoms per particle cost 74 s a run at 1e5). Wall time
(time.perf_counter) and CPU time (time.process_time, in the engine's own process: what the engine
costs when the machine is shared) are both reported; the scaling exponent alpha of the time per
step ~ N^alpha is fitted between the two sizes.

reference_over_this (cpu_: from CPU seconds) is the median over the rounds of each round's
reference / engine throughput: the two runs of a round are seconds apart, so a change of the
machine's load between rounds (other sessions start and stop) cancels in the round's ratio,
where a ratio of two medians keeps it (one run had 1.15 at 1e5 and another an hour later 0.76)."""
from __future__ import annotations

import math
import os
import platform

import numpy as np

from partival.reference import sph
from partival.validate import cases
from . import benchmark

# fluid columns a x 2a, a = 1 m: dx = a / n gives 2 n^2 fluid particles
FULL = ((70, 100), (224, 40))  # 9800 and 100352 particles; steps
QUICK = ((15, 80), (30, 80))  # 450 and 1800 particles; 80 steps: the stepping is the run less a one-step run, and 20 steps (5 ms) left that difference within the noise of a loaded machine (a fresh-clone make test read a CPU time <= 0)


def _scene(n, steps):
    s = cases.load("sph.dam_break").override({"geometry.dx": 1.0 / n, "time.samples": 1, "time.t_end": 1.0})
    dt = sph.resolve_dt(s)  # below the CFL bound at every size
    return s.override({"time.dt": dt, "time.t_end": steps * dt})


def _reference_steps(n, steps, build=None):
    """(wall, cpu, steps, fluid particles) of the stepping of build(n, steps) (default _scene):
    the run less a one-step run (whose time is the first neighbour build and evaluation, one
    step, the samples)."""
    s = (build or _scene)(n, steps)
    one = sph.simulate(s.override({"time.t_end": s.time["dt"]})).meta
    m = sph.simulate(s).meta
    return m["run_s"] - one["run_s"], m["run_cpu_s"] - one["run_cpu_s"], m["steps"] - one["steps"], m["n_fluid"]


def _reference(s, steps, build=None):
    """_reference_steps in a kept child of its own session, as every peer runs in one: with the
    kernel's autogroup scheduling (Linux's default) each session gets an equal share of a loaded
    machine, so a reference timed in the benchmark's process, whose session may hold other busy
    processes (the report's workers), got a smaller share than the peer's fresh session."""
    from partival.validate.adapters.child import run_isolated
    n = round(1.0 / s.geometry["dx"])  # a Scene does not pickle: the child builds it again
    return run_isolated(_reference_steps, n, steps, build, keep=CHILD)


CHILD = "bench_reference"


def _pysph(s):
    from partival.validate.adapters import pysph_engine
    d, out = pysph_engine.run_pysph(s)
    return out["run_s"], out["run_cpu_s"], out["steps"], len(d["xf"])


_SCRIPT = {}  # (dx, steps) -> the LAMMPS script of the size being measured


def _lammps(s, steps):
    """One timed LAMMPS run; the script (and its data file) is built once per size and reused
    by its repeats (building it builds the reference's state: 0.4 s at 1e5 particles)."""
    from partival.validate.adapters.lammps_sph import build_script, time_steps
    key = (s.geometry["dx"], steps)
    if key not in _SCRIPT:
        _SCRIPT.clear()
        _SCRIPT[key] = build_script(s)
    wall, nf, cpu = time_steps(s, steps, script=_SCRIPT[key])
    return wall, cpu, steps, nf


def _engines(notes):
    """(label, run(scene, steps)) of the engines present; the absent ones noted."""
    out = [("reference (numba, binned pair loops)", _reference)]
    from partival.validate.adapters import lammps_core, pysph_engine
    reason = pysph_engine.available()
    if reason is None:
        out.append(("PySPH WCSPHScheme (Cython, serial)", lambda s, n: _pysph(s)))
    else:
        notes.append(f"PySPH n/a: {reason}")
    reason = lammps_core.available()
    if reason is None:
        out.append(("LAMMPS sph/taitwater (serial, 1 rank)", _lammps))
    else:
        notes.append(f"LAMMPS n/a: {reason}")
    return out


def _measure(engines, s, steps, repeats):
    """{label: [(wall, cpu, steps, particles), ...]} over repeats + 1 interleaved rounds, every
    other round in the reverse order (a trend within a round then favours no engine)."""
    runs = {label: [] for label, _ in engines}
    for k in range(repeats + 1):
        for label, fn in engines[::-1] if k % 2 else engines:
            runs[label].append(fn(s, steps))
    return {label: r[1:] for label, r in runs.items()}  # the first round warms up


def _paired(ref_runs, runs, i) -> list[float]:
    """Each round's reference throughput over the engine's (i: 0 wall, 1 CPU seconds)."""
    return [(a[3] * a[2] / a[i]) / (b[3] * b[2] / b[i]) for a, b in zip(ref_runs, runs)]


def _row(size, label, runs, ref_runs):
    wall = float(np.median([r[0] for r in runs]))
    cpu = float(np.median([r[1] for r in runs]))
    steps, nf = runs[0][2], runs[0][3]
    mine = runs is ref_runs
    return dict(size=size, engine=label, particles=nf, steps=steps, seconds=wall, cpu_seconds=cpu,
                particle_steps_per_s=nf * steps / wall, cpu_particle_steps_per_s=nf * steps / cpu,
                reference_over_this=None if mine else float(np.median(_paired(ref_runs, runs, 0))),
                cpu_reference_over_this=None if mine else float(np.median(_paired(ref_runs, runs, 1))),
                ratio_to_reference=None, cpu_ratio_to_reference=None, scaling_exponent=None)


def _sizes(engines, sizes, repeats, notes, build=None) -> list[dict]:
    """The rows of every size: each engine's medians and its paired ratio to the reference
    (build(n, steps): the scene, default _scene)."""
    rows = []
    for n, steps in sizes:
        s = (build or _scene)(n, steps)
        runs = _measure(engines, s, steps, repeats)
        size = f"a/{n}"
        ref = runs[engines[0][0]]
        block = [_row(size, label, runs[label], ref) for label, _ in engines]
        notes += [f"{size}, reference / {label.split(' (')[0]} in each round: wall "
                  f"{', '.join(f'{q:.2f}' for q in _paired(ref, runs[label], 0))}; CPU "
                  f"{', '.join(f'{q:.2f}' for q in _paired(ref, runs[label], 1))}" for label, _ in engines[1:]]
        for r in block:
            r["ratio_to_reference"] = r["particle_steps_per_s"] / block[0]["particle_steps_per_s"]
            r["cpu_ratio_to_reference"] = r["cpu_particle_steps_per_s"] / block[0]["cpu_particle_steps_per_s"]
        rows += block
    return rows


COLUMNS = ["size", "engine", "particles", "steps", "seconds", "cpu_seconds", "particle_steps_per_s",
           "cpu_particle_steps_per_s", "reference_over_this", "cpu_reference_over_this",
           "ratio_to_reference", "cpu_ratio_to_reference", "scaling_exponent"]


def scaling(rows, engines):
    """scaling_exponent on each engine's larger size: alpha of CPU seconds per step ~ N^alpha
    between its two sizes."""
    for label, _ in engines:
        a, b = [r for r in rows if r["engine"] == label]
        ta, tb = a["cpu_seconds"] / a["steps"], b["cpu_seconds"] / b["steps"]
        b["scaling_exponent"] = math.log(tb / ta) / math.log(b["particles"] / a["particles"])


@benchmark("sph_dam_break", "SPH dam break: particle-steps per second at 1e4 and 1e5 particles "
           "(reference, PySPH, LAMMPS)")
def sph_dam_break(quick: bool = False) -> dict:
    sizes = QUICK if quick else FULL
    from partival.validate.adapters.child import discard
    repeats = 1 if quick else 5
    notes = []
    engines = _engines(notes)
    try:
        rows = _sizes(engines, sizes, repeats, notes)
    finally:
        discard(CHILD)
    scaling(rows, engines)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    notes += [f"{'quick' if quick else 'full'} mode: dx = a/n for n in {[n for n, _ in sizes]}, dt 0.99x the "
              f"CFL bound, {[st for _, st in sizes]} steps, median of {repeats} interleaved rounds after a "
              "warm-up round; wall particles are not counted",
              f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores (shared), "
              f"load average {load:.1f} at the end; one thread per engine",
              "reference_over_this: the reference's wall-clock throughput over this engine's, the median "
              "of the rounds' ratios (above 1: the reference is faster); cpu_reference_over_this: the same "
              "from CPU seconds (robust to other processes on the machine); ratio_to_reference and "
              "cpu_ratio_to_reference (old keys): this engine's median throughput over the reference's",
              "scaling_exponent: alpha of CPU seconds per step ~ N^alpha between the two sizes (1: O(N))",
              "the engines differ in walls and kernel (LAMMPS: Lucy, fixed walls; PySPH: solids, XSPH; the "
              "reference: cubic spline, dummy walls): the same dam break, not the same arithmetic"]
    return {"columns": COLUMNS, "rows": rows, "notes": notes}
