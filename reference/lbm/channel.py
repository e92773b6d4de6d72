"""A body-force Poiseuille channel at a given resolution, for cross-method figures (e.g. the
lattice gas's channel): returns the LBM steady profile, the analytic parabola and the wall time."""
from __future__ import annotations

import time

import numpy as np

from .. import scene as sc


def poiseuille_channel(ny: int, tau: float = 1.0, model: str = "bgk", reynolds: float = 2.0,
                       nx: int = 4, implementation: str = "numba", steady_tol: float = 1e-15) -> dict:
    """Run the half-way bounce-back channel of height ny cells (Guo force for u_max = Re nu/ny) to
    steady state. Returns y (ny,) node heights in units of ny (walls at 0 and 1), u (ny,) the
    x-averaged LBM velocity, u_ref (ny,) the parabola, error = max|u - u_ref| / max u_ref,
    wall_s (the simulate() wall time, s), steps, nu."""
    from .. import lbm
    raw = {"case": {"method": "lbm", "title": f"Poiseuille channel, ny = {ny}"},
           "geometry": {"dx": 1.0 / ny, "nx": nx},
           "effects": {"collision": {"model": model, "tau": tau},
                       "force": {"model": "guo", "reynolds": reynolds},
                       "walls": {"model": "bounce_back", "sides": "channel"}},
           "time": {"t_viscous": 20.0, "steady_tol": steady_tol, "check_every": 200, "implementation": implementation}}
    scene = sc.from_dict(raw, "<lbm_channel>")
    t0 = time.perf_counter()
    traj = lbm.simulate(scene)
    wall = time.perf_counter() - t0
    lat = lbm.Lattice(scene)
    eta = np.arange(ny) + 0.5
    u_ref = lat.force[0] / (2 * lat.nu) * eta * (ny - eta)
    u = traj.fields["u"][-1, 0].mean(0)
    return dict(y=eta / ny, u=u, u_ref=u_ref, error=float(np.abs(u - u_ref).max() / u_ref.max()),
                wall_s=wall, steps=traj.meta["steps"], nu=lat.nu)
