"""Observables of the lattice beam (reference.beam) and of its peers (skfem, lammps).

Every beam engine returns fields "deflection" (1,) and "curve" (M,) at the same stations, so
these observables are engine-independent. FEA and direct-solve references are computed here
from the scene (validate.adapters.get("skfem").run, reference.beam.direct) and cached.
"""
from __future__ import annotations

import numpy as np

from reference import beam as rb
from reference import lattices
from ..adapters import get
from ..analytic.beam import beam_theory
from . import observable


def deflection_of(traj) -> float:
    return float(traj.fields["deflection"][0])


def at_run(traj, scene):
    """The scene at the resolution `traj` was run with (a convergence study hands observables
    its base scene, the run its swept one)."""
    return rb.resolved(scene, traj.meta.get("rows"))


def fea(scene, cells=None):
    """The skfem run of this scene (at fea_cells, or at `cells` elements across the height);
    the adapter caches its solves."""
    return get("skfem").run(scene.override({"geometry.fea_cells": int(cells)}) if cells else scene)


_DIRECT: dict = {}


def _direct(scene):
    """(lattice, u (N, 2)) of the sparse direct solve of the scene's network (cached)."""
    key = (scene.path, repr(sorted(scene.raw.items(), key=str)))
    if key not in _DIRECT:
        if len(_DIRECT) > 32:
            _DIRECT.clear()
        lat, _ = rb.build(scene)
        _DIRECT[key] = (lat, rb.direct(lat)[0])
    return _DIRECT[key]


@observable("deflection", method="beam")
def deflection(traj, scene) -> float:
    """Deflection at the station (cantilever tip / three-point midspan), m, positive down:
    minus the mean of u_y over the rows' heights."""
    return deflection_of(traj)


@observable("fea_ratio", method="beam")
def fea_ratio(traj, scene) -> float:
    """DEM/FEA: this engine's deflection over the plane-stress FEA's (skfem, fea_cells)."""
    scene = at_run(traj, scene)
    return deflection_of(traj) / deflection_of(fea(scene))


@observable("fea_ratio_error", method="beam")
def fea_ratio_error(traj, scene) -> float:
    """|DEM/FEA - 1|: converges as 1/Ny^2 (the discrete inertia I_d = I (1 - 1/Ny^2))."""
    return abs(fea_ratio(traj, scene) - 1.0)


@observable("continuum_error", method="beam")
def continuum_error(traj, scene) -> float:
    """|w - w_FEA,ref| / w_FEA,ref against the converged FEA (fea_cells_ref elements across)."""
    scene = at_run(traj, scene)
    ref = deflection_of(fea(scene, scene.geometry["fea_cells_ref"]))
    return abs(deflection_of(traj) - ref) / ref


@observable("direct_difference", method="beam")
def direct_difference(traj, scene) -> float:
    """|w - w_direct| / w_direct: this engine's deflection against the sparse direct solve of the
    same spring network (the exact answer of the discrete model)."""
    scene = at_run(traj, scene)
    lat, u = _direct(scene)
    ref = float(lat.curve(u, lat.station)[0])
    return abs(deflection_of(traj) - ref) / abs(ref)


@observable("field_difference", method="beam")
def field_difference(traj, scene) -> float:
    """max_i |u_i - u_i,direct| / max_i |u_i,direct| over every site and component."""
    scene = at_run(traj, scene)
    lat, u = _direct(scene)
    return float(np.abs(traj.x[-1] - traj.x[0] - u).max() / np.abs(u).max())


@observable("peak_displacement", method="beam")
def peak_displacement(traj, scene) -> float:
    """max|u| / max|u_direct| at the end of the run (stability criterion: bounded runs ~ 1)."""
    scene = at_run(traj, scene)
    lat, u = _direct(scene)
    return float(np.abs(traj.x[-1] - traj.x[0]).max() / np.abs(u).max())


def _theory_error(traj, scene, shear):
    scene = at_run(traj, scene)
    discrete = traj.meta.get("engine") != "skfem"
    return abs(beam_theory(scene, shear, discrete) / deflection_of(traj) - 1.0)


@observable("euler_bernoulli_error", method="beam")
def euler_bernoulli_error(traj, scene) -> float:
    """|w_EB / w - 1|, EB with I_d for lattice engines and H^3/12 for the FEA."""
    return _theory_error(traj, scene, False)


@observable("timoshenko_error", method="beam")
def timoshenko_error(traj, scene) -> float:
    """|w_Timoshenko / w - 1| (Cowper's kappa), I_d for lattice engines, H^3/12 for the FEA."""
    return _theory_error(traj, scene, True)


@observable("residual", method="beam")
def residual(traj, scene) -> float:
    """Relative residual force sum|F| / sum|f_ext| where the run stopped (0 for the direct solve)."""
    return float(traj.meta.get("residual", 0.0))


@observable("dynamics_steps", method="beam")
def dynamics_steps(traj, scene) -> float:
    """Time steps the damped dynamics took to reach the residual tolerance."""
    return float(traj.meta.get("steps", 0))


@observable("dynamics_slowdown", method="beam")
def dynamics_slowdown(traj, scene) -> float:
    """Wall time of this run's solve over the sparse direct solve's (same lattice)."""
    lat, _ = rb.build(scene)
    _, direct_s = rb.direct(lat)
    return float(traj.meta["run_s"]) / direct_s


@observable("floppy_modes", method="beam")
def floppy_modes(traj, scene) -> float:
    """Mechanisms of the supported spring network (Maxwell-Calladine: free dofs - rank)."""
    lat, _ = rb.build(scene)
    return float(rb.floppy_modes(lat))


def _patch_constants(scene):
    """Homogenised (C11, C12, C66), N/m, of a periodic 4x4 patch of the scene's lattice and springs."""
    g, eff = scene.geometry, scene.effects
    a, k = g["spacing"], eff["bonds"].params["k"]
    if g["lattice"] == "triangular":
        x, box = lattices.triangular(4, 4, a)
        i, j, dx = lattices.bonds(x, 1.1 * a, box)
        kb = np.full(len(i), k)
    else:
        x, box = lattices.square(4, 4, a)
        diag = "diagonal" in eff
        i, j, dx = lattices.bonds(x, (1.5 if diag else 1.1) * a, box)
        kb = np.where(np.linalg.norm(dx, axis=1) > 1.2 * a, eff["diagonal"].params["k"] if diag else 0.0, k)
    C = lattices.elastic_constants(x, box, i, j, dx, kb)
    return C[0, 0], C[0, 1], C[2, 2]


@observable("shear_stiffness", method="beam")
def shear_stiffness(traj, scene) -> float:
    """C66 / C11 of the homogenised periodic patch (0: no shear stiffness)."""
    c11, _, c66 = _patch_constants(scene)
    return float(c66 / c11)


@observable("anisotropy", method="beam")
def anisotropy(traj, scene) -> float:
    """|C11 - C12 - 2 C66| / C11: zero for an isotropic 2D lattice."""
    c11, c12, c66 = _patch_constants(scene)
    return float(abs(c11 - c12 - 2 * c66) / c11)


@observable("poisson_ratio", method="beam")
def poisson_ratio(traj, scene) -> float:
    """nu = C12 / C11 of the homogenised patch (plane stress, 2D)."""
    c11, c12, _ = _patch_constants(scene)
    return float(c12 / c11)


def _order_study(scene):
    cells = [int(c) for c in scene.geometry["fea_cells_sweep"]]
    if len(cells) < 3:
        raise ValueError(f"{scene.path}: geometry.fea_cells_sweep needs 3 or more mesh sizes")
    w = np.array([deflection_of(fea(scene, c)) for c in cells])
    h = 1.0 / np.asarray(cells, float)
    diffs = np.abs(np.diff(w))  # successive differences converge at the same order, no reference needed
    p = float(np.polyfit(np.log(h[1:]), np.log(diffs), 1)[0])
    ratio = h[-2] / h[-1]
    finest = float(diffs[-1] / (ratio**p - 1) / abs(w[-1]))  # Richardson estimate of the finest error
    return p, finest


@observable("fea_order", method="beam")
def fea_order(traj, scene) -> float:
    """Observed order of the FEA deflection under mesh refinement (geometry.fea_cells_sweep),
    from the successive differences |w_h - w_h/2| ~ h^p."""
    return _order_study(scene)[0]


@observable("fea_finest_error", method="beam")
def fea_finest_error(traj, scene) -> float:
    """Richardson estimate of the relative error of the finest FEA mesh of the sweep."""
    return _order_study(scene)[1]
