"""SPH throughput: particle-steps per second on the dam break (cases/sph/dam_break.toml) at about
1e4 fluid particles, the reference, PySPH and LAMMPS measured in one run (medians of repeats;
stepping only: setup, code generation and the first neighbour build are excluded)."""
from __future__ import annotations

import os
import platform

import numpy as np

from reference import sph
from validate import cases
from . import benchmark


def _scene(quick):
    dx = 1 / 20 if quick else 1 / 70  # 800 or 9800 fluid particles (column a x 2a, a = 1 m)
    steps = 40 if quick else 100
    dt = 1e-4
    s = cases.load("sph.dam_break").override({
        "geometry.dx": dx, "time.dt": dt, "time.t_end": steps * dt, "time.samples": 1})
    return s, steps


@benchmark("sph_dam_break", "SPH dam break: particle-steps per second (reference, PySPH, LAMMPS)")
def sph_dam_break(quick: bool = False) -> dict:
    s, steps = _scene(quick)
    repeats = 1 if quick else 3
    rows, notes = [], []
    ref = []
    for _ in range(repeats + 1):  # first run warms caches
        tr = sph.simulate(s)
        ref.append(tr.meta["run_s"])
    nf = tr.meta["n_fluid"]
    ref_s = float(np.median(ref[1:]))
    rows.append(dict(engine="reference (numpy + cKDTree)", particles=nf, steps=tr.meta["steps"],
                     seconds=ref_s, particle_steps_per_s=nf * tr.meta["steps"] / ref_s, ratio_to_reference=1.0))
    from validate.adapters import pysph_engine
    reason = pysph_engine.available()
    if reason is None:
        runs = [pysph_engine.run_pysph(s)[1] for _ in range(repeats + 1)]
        secs = float(np.median([r["run_s"] for r in runs[1:]]))
        n = runs[-1]["steps"]
        rows.append(dict(engine="PySPH WCSPHScheme (Cython, serial)", particles=nf, steps=n, seconds=secs,
                         particle_steps_per_s=nf * n / secs, ratio_to_reference=ref_s / secs * n / tr.meta["steps"]))
    else:
        notes.append(f"PySPH n/a: {reason}")
    from validate.adapters import lammps_core
    reason = lammps_core.available()
    if reason is None:
        from validate.adapters.lammps_sph import time_steps
        secs = float(np.median([time_steps(s, steps)[0] for _ in range(repeats)]))
        rows.append(dict(engine="LAMMPS sph/taitwater (serial, 1 rank)", particles=nf, steps=steps, seconds=secs,
                         particle_steps_per_s=nf * steps / secs, ratio_to_reference=ref_s / secs))
    else:
        notes.append(f"LAMMPS n/a: {reason}")
    for r in rows:
        r["ratio_to_reference"] = r["particle_steps_per_s"] / rows[0]["particle_steps_per_s"]
    notes += [f"{'quick' if quick else 'full'} mode: dx = a/{round(1 / s.geometry['dx'])}, dt = {s.time['dt']} s, "
              f"{steps} steps, median of {repeats} after a warm-up; wall particles are not counted",
              f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores (shared)",
              "the engines differ in walls and kernel (LAMMPS: Lucy, fixed walls; PySPH: solids, XSPH): "
              "the same dam break, not the same arithmetic"]
    return {"columns": ["engine", "particles", "steps", "seconds", "particle_steps_per_s", "ratio_to_reference"],
            "rows": rows, "notes": notes}
