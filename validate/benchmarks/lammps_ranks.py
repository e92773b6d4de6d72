"""LAMMPS across MPI ranks: the speedup of `--np 2` over one rank for every LAMMPS method (DEM,
beam, peridynamics, SPH), and how far the two runs' positions differ.

Each scene runs with 1 and with 2 ranks in the same process run (median of `repeats` of the
whole engine call, input writing and start-up included), so the ratio is measured side by side
on one machine; the machine's load is what it is (the report states the cores). Never a test.
The one-rank runs here start a fresh child each (PARTIVAL_LAMMPS_FRESH), as `mpiexec` starts
its ranks: both sides pay the start-up. The suite's own one-rank runs keep their child
(partival.validate.adapters.child), so there `--np 2` also pays about a second of start-up a run more.
"""
from __future__ import annotations

import os
import time

import numpy as np

from . import benchmark

# (case, overrides of the full run, overrides of the quick run): sizes at which 2 ranks can help;
# the short mode runs the first only (each side of a quick run is mostly the 1-1.5 s start-up)
SCENES = [
    ("dem.pour", {"time.t_end": 0.02}, {}),  # the first fifth of the pour: 2,000 steps of 10,000 spheres
    ("beam.cantilever", {}, {}),
    ("peridynamics.cross_engine_elastic", {}, {}),
    ("sph.dam_break", {}, {}),
]


def _run(scene, n, repeats):
    from ..adapters import get
    os.environ["PARTIVAL_LAMMPS_NP"] = str(n)
    os.environ["PARTIVAL_LAMMPS_FRESH"] = "1"
    walls, traj = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        traj = get("lammps").run(scene)
        walls.append(time.perf_counter() - t0)
    return float(np.median(walls)), traj


@benchmark("lammps_ranks", "LAMMPS with 2 MPI ranks against 1: speedup and agreement, per method", alone=True)
def lammps_ranks(quick: bool):
    from ..adapters import get
    from ..cases import load
    saved, fresh = os.environ.get("PARTIVAL_LAMMPS_NP"), os.environ.get("PARTIVAL_LAMMPS_FRESH")
    rows, notes = [], []
    try:
        for cid, full, fast in SCENES[:1] if quick else SCENES:
            scene = load(cid, quick=quick, sets=fast if quick else full)
            why = get("lammps").supports(scene)
            if why:
                notes.append(f"{cid}: n/a ({why})")
                continue
            repeats = 1 if quick else 2  # an information row (the speedup of LAMMPS's own ranks)
            t1, a = _run(scene, 1, repeats)
            t2, b = _run(scene, 2, repeats)
            diff = float(np.abs(a.x - b.x).max() / max(np.abs(a.x).max(), 1e-300))
            rows.append(dict(case=cid, method=scene.method, particles=int(a.x.shape[1]), wall_1_s=t1,
                             wall_2_s=t2, speedup=t1 / t2, max_rel_position_difference=diff))
    finally:
        for name, value in (("PARTIVAL_LAMMPS_NP", saved), ("PARTIVAL_LAMMPS_FRESH", fresh)):
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
    notes.append(f"{os.cpu_count()} cores on this machine, load average {os.getloadavg()[0]:.2f} at the end; "
                 "the 2-rank runs decompose the box in two (LAMMPS's default processor grid)")
    notes.append("positions agree to round-off where the sums only change order (peridynamics, SPH, the pair "
                 "impacts of DEM); the beam is a minimisation stopped at a tolerance; a poured bed is chaotic, "
                 "so round-off grows there (DEM pour)")
    if quick:
        notes.append("short mode: DEM only; the full report runs every LAMMPS method")
    notes.append("both walls include the start-up: the 1-rank runs here start a fresh child each, as mpiexec "
                 "starts its ranks; the suite's own 1-rank runs keep their child and skip it (about 1 s a run)")
    return dict(columns=["case", "method", "particles", "wall_1_s", "wall_2_s", "speedup",
                         "max_rel_position_difference"], rows=rows, notes=notes)
