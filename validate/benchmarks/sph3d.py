"""SPH throughput in 3D: particle-steps per second of the 3D dam break (the column of
cases/sph/dam_break.toml, a x 2a, given a depth a/2 across a tank 3a long; geometry.dimension = 3)
at about 1e4 and 1e5 fluid particles, the reference (the compiled 3D pair loops,
reference/sph/kernels3d.py) against LAMMPS serial (pair sph/taitwater in 3D, one rank), both
measured in one run, repeats interleaved, medians after a warm-up round (the harness of
validate/benchmarks/sph.py). Stepping only: setup and the first neighbour build excluded; wall
particles are not counted. reference_over_this = the reference's throughput over LAMMPS's
(> 1: the reference is faster), from wall and from CPU seconds; the scaling exponent alpha of
the CPU time per step ~ N^alpha is fitted between the two sizes."""
from __future__ import annotations

import os
import platform


from partival.reference import sph
from partival.validate import cases
from . import benchmark
from partival.validate.adapters.child import discard
from .sph import CHILD, COLUMNS, _lammps, _reference, _sizes, scaling

# dx = a / n: n * 2n * n/2 = n^3 fluid particles
FULL = ((22, 10), (46, 10))  # 10648 and 97336 fluid particles (plus 2.5e4 and 1.05e5 wall particles); steps
QUICK = ((8, 20), (12, 20))  # 512 and 1728 (20 steps: the run less a one-step run stays well above the noise)


LARGE = ((46, 10), (100, 10))  # 97336 and 1e6 fluid particles (2e5 and 1.9e6 with the walls)


def large(repeats: int = 2) -> list[dict]:
    """The rows of the benchmark at ~1e5 and 1e6 fluid particles (LARGE), reference against LAMMPS
    serial, the same harness and scaling fit (_rows); about 3 minutes on this machine, so not in
    the report (docs/sph.md)."""
    return _rows(LARGE, repeats, [])


def _rows(sizes, repeats, notes) -> list[dict]:
    """The reference and (where it loads) LAMMPS at `sizes`, interleaved (sph._sizes), the
    reference's own ratios 1, the scaling exponent on the larger size; an absent LAMMPS in notes."""
    from partival.validate.adapters import lammps_core
    engines = [("reference (numba, 3D binned pair loops)", lambda s, k: _reference(s, k, scene))]
    reason = lammps_core.available()
    if reason is None:
        engines.append(("LAMMPS sph/taitwater 3D (serial, 1 rank)", _lammps))
    else:
        notes.append(f"LAMMPS n/a: {reason}")
    try:
        rows = _sizes(engines, sizes, repeats, notes, build=scene)
    finally:
        discard(CHILD)
    for r in rows:  # the reference's own row
        if r["reference_over_this"] is None:
            r["reference_over_this"] = r["cpu_reference_over_this"] = 1.0
    scaling(rows, engines)
    return rows


def scene(n, steps):
    """The 3D dam break at dx = a/n, `steps` steps at the pre-flight dt."""
    s = cases.load("sph.dam_break").override({"geometry.dimension": 3, "geometry.dx": 1.0 / n, "geometry.width": 3.0,
                                              "geometry.depth": 0.5, "time.samples": 1, "time.t_end": 1.0})
    dt = sph.resolve_dt(s)
    return s.override({"time.dt": dt, "time.t_end": steps * dt})


@benchmark("sph_dam_break_3d", "SPH 3D dam break: particle-steps per second at 1e4 and 1e5 particles "
           "(reference against LAMMPS serial)")
def sph_dam_break_3d(quick: bool = False) -> dict:
    sizes = QUICK if quick else FULL
    repeats = 1 if quick else 2
    notes = []
    rows = _rows(sizes, repeats, notes)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    notes += [f"{'quick' if quick else 'full'} mode: dx = a/n for n in {[n for n, _ in sizes]}, {[st for _, st in sizes]} "
              f"steps at the pre-flight dt, median of {repeats} interleaved repeats after a warm-up round",
              f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores (shared), load average "
              f"{load:.1f} at the end; one thread per engine",
              "reference_over_this: the reference's throughput over the row's engine's (> 1: the reference is faster; "
              "1 on the reference's own row); ratio_to_reference is its inverse (the 2D table's column)",
              "the engines differ in kernel and walls (LAMMPS: Lucy, fixed walls; the reference: cubic spline, "
              "dummy walls), with the same particles and neighbours within the same support: the same dam break, "
              "not the same arithmetic",
              "1e6 particles: outside the report's time budget (about 3 minutes with the 1e5 size: large() runs "
              "them); docs/sph.md gives its measurement (2026-12-25: reference / LAMMPS 2.20 wall, 1.90 CPU)"]
    return {"columns": COLUMNS, "rows": rows, "notes": notes}
