"""Benchmarks of Problem 9.1: work-precision of the four routes to the beam's deflection, and the
lattice table (packing fractions, Maxwell counts, homogenised constants)."""
from __future__ import annotations

import math
import time

import numpy as np

from reference import beam as rb
from reference import lattices as L
from reference.scene import from_dict, thaw
from .. import cases
from ..adapters import get
from . import benchmark


def _timed(fn, repeats):
    fn()  # warm-up
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
    return out, float(np.median(walls))


@benchmark("beam_workprecision", "Problem 9.1 work-precision: cantilever tip-deflection error against wall time")
def workprecision(quick: bool) -> dict:
    """Error |w - w_FEA,ref| / w_FEA,ref (converged continuum of the same geometry: 32 P2 elements
    across the height for the FEA route, 16 for the lattice routes, whose L/H moves slightly with
    the rows) against the median wall time: the lattice routes (direct solve, damped dynamics, LAMMPS) are
    refined by rows (their error is the lattice's discreteness, ~1/Ny^2), the FEA by its mesh."""
    base = cases.load("beam.cantilever")
    P = lambda sc: sc.effects["load"].params["P"]
    ref32 = get("skfem").run(base.override({"geometry.fea_cells": 32})).fields["deflection"][0] / P(base)
    plan = {"direct lattice solve": [4, 8, 16] if quick else [4, 8, 16, 32],
            "DEM dynamics (damped VV)": [4] if quick else [4, 8],
            "LAMMPS (CG minimise)": [4, 8] if quick else [4, 8, 16],
            "FEA (scikit-fem P2)": [2, 4, 8] if quick else [2, 4, 8, 16]}
    rows, reps = [], 1 if quick else 3
    for route, values in plan.items():
        for v in values:
            ref = ref32
            if route.startswith("FEA"):
                s = base.override({"geometry.fea_cells": v})
                get("skfem").run(s)  # the adapter caches solves: time a fresh, uncached one
                from ..adapters import skfem as fe
                fe.solve.cache_clear()
                t0 = time.perf_counter()
                traj = get("skfem").run(s)
                wall, res = time.perf_counter() - t0, f"{v} cells"
            else:
                sets = {"geometry.rows": v}
                if route.startswith("DEM"):  # the dynamics case: same lattice, its [time] and damping
                    s = cases.load("beam.dynamics").override(dict(sets, **{"time.tolerance": 1e-8}))
                else:
                    s = base.override(sets)
                engine = "lammps" if route.startswith("LAMMPS") else "reference"
                if engine == "lammps" and get("lammps").supports(s):
                    continue
                traj, wall = _timed(lambda: get(engine).run(s), 1 if route.startswith("DEM") else reps)
                res = f"{v} rows"
            if not route.startswith("FEA"):  # the continuum of the same geometry (L/H moves with rows)
                ref = get("skfem").run(s.override({"geometry.fea_cells": 16})).fields["deflection"][0] / P(s)
            err = abs(traj.fields["deflection"][0] / P(s) - ref) / ref  # compliance: w / P
            rows.append(dict(route=route, resolution=res, error=float(err), median_s=wall))
    notes = ["error against the converged plane-stress FEA of the same geometry (32 P2 elements across the "
             "height for the FEA route, 16 (error 6e-5) for the lattice routes); the lattice "
             "routes converge to the continuum as 1/Ny^2, so their error is the lattice's, not the solver's",
             "DEM dynamics to sum|F|/sum|f_ext| < 1e-8, dt = 0.78 s (0.95 of 2/w_max), critical damping of mode 1",
             "wall times on this machine (2 shared cores); medians of repeats after a warm-up (FEA: one "
             "uncached solve)"]

    def figure(path):
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        for route in plan:
            pts = [(r["median_s"], r["error"]) for r in rows if r["route"] == route]
            if pts:
                ax.loglog(*zip(*pts), "o-", label=route)
        ax.set_xlabel("median wall time, s")
        ax.set_ylabel("|w - w_continuum| / w_continuum")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)

    return dict(columns=["route", "resolution", "error", "median_s"], rows=rows, notes=notes, figure=figure)


@benchmark("lattices", "Lattices (10.2.4): packing fractions, Maxwell counts, homogenised constants")
def lattice_table(quick: bool) -> dict:
    """Packing fraction (discs/spheres of radius a/2) against pi/(2 sqrt 3), pi/4, pi/(3 sqrt 2);
    Maxwell counts of periodic patches and of the supported 4-row cantilever; C11, C12, C66 / k."""
    rows = []
    for name, (x, box), exact in (("triangular", L.triangular(8, 8), math.pi / (2 * math.sqrt(3))),
                                  ("square", L.square(8, 8), math.pi / 4),
                                  ("FCC", L.fcc(3), math.pi / (3 * math.sqrt(2))),
                                  ("HCP", L.hcp(3, 2, 3), math.pi / (3 * math.sqrt(2)))):
        rows.append(dict(lattice=name, packing=L.packing_fraction(x, box), exact=exact,
                         coordination=int(L.coordination(x, box, 1.05)[0])))
    for name, make, cut, kd in (("triangular NN", L.triangular, 1.1, None), ("square NN", L.square, 1.1, None),
                                ("square + diagonals k/2", L.square, 1.5, 0.5)):
        x, box = make(6, 6)
        i, j, dx = L.bonds(x, cut, box)
        k = np.where(np.linalg.norm(dx, axis=1) > 1.2, kd or 0.0, 1.0)
        C = L.elastic_constants(x, box, i, j, dx, k)
        m = L.maxwell_count(len(x), i, j, dx, rigid_modes=2)
        rows.append(dict(lattice=f"{name} (periodic 6x6)", dof=m["dof"], constraints=m["constraints"],
                         floppy=m["floppy"], self_stress=m["self_stress"], rigid=m["rigid"],
                         C11=float(C[0, 0]), C12=float(C[0, 1]), C66=float(C[2, 2])))
    braced = cases.load("beam.square").override({"geometry.rows": 4})
    raw = thaw(braced.raw)
    del raw["effects"]["diagonal"]
    unbraced = from_dict(raw, braced.path, braced.id)
    for scene, label in ((cases.load("beam.cantilever").override({"geometry.rows": 4}), "triangular cantilever, 4 rows"),
                         (braced, "braced square cantilever, 4 rows"), (unbraced, "square NN cantilever, 4 rows")):
        lat, _ = rb.build(scene)
        rows.append(dict(lattice=label, dof=2 * lat.n - len(lat.fixed), constraints=int((lat.k > 0).sum()),
                         floppy=rb.floppy_modes(lat), rigid=rb.floppy_modes(lat) == 0))
    return dict(columns=["lattice", "packing", "exact", "coordination", "dof", "constraints", "floppy",
                         "self_stress", "rigid", "C11", "C12", "C66"], rows=rows,
                notes=["C in units of k (N/m, 2D); dof excludes the 2 translations of a periodic patch"])
