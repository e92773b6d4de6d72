"""The 3D SPH reference (geometry.dimension = 3): the compiled 3D pair loops (reference/sph/kernels3d.py)
against the numpy terms, layouts and their counts, the 3D pair search against all pairs, pre-flight in 3D
(limits, memory, refusals), the judges' 3D kernel normalisations, and the 2D path unchanged."""
import numpy as np
import pytest
from scipy.integrate import quad

from partival.reference import sph
from partival.reference.schema import SceneError
from partival.reference.sph.geometry import build_layout, counts
from partival.reference.sph.pairs import brute_pairs, pairs
from partival.reference.sph.smoothing import KERNELS
from partival.validate import cases
from partival.validate.analytic.sph_kernels import KERNELS as JUDGE
from sph_paths import assert_paths_equal


BOX = {"geometry.kind": "periodic", "geometry.width": 0.5, "geometry.height": 0.5, "geometry.depth": 0.5,
       "initial.density": "uniform"}
MODELS = [
    ("hydrostatic_3d", {}),  # continuity, Tait, dummy walls, symmetric, artificial, gravity
    ("hydrostatic_3d", {"effects.walls.model": "fixed", "geometry.kernel": "wendland_c2"}),
    ("hydrostatic_3d", {"effects.walls": {"model": "repulsive", "D": 25.0}}),
    ("hydrostatic_3d", {"effects.walls.model": "fixed", "effects.density.model": "continuity_half_step",
                        "time.integrator": "velocity_verlet", "geometry.kernel": "lucy", "geometry.h_factor": 2.6}),
    ("poiseuille_3d", {}),  # summation, linear EOS, dummy walls, Morris, periodic x and z
    ("poiseuille_3d", {"geometry.dx": 1e-4}),  # two bins on each periodic axis, no skin: the density on the walk
    ("poiseuille_3d", {"geometry.kernel": "wendland_c4", "effects.pressure.model": "adami"}),
    ("hydrostatic_3d", dict(BOX, **{"effects.pressure.model": "chapter"})),
    ("hydrostatic_3d", dict(BOX, **{"effects.viscosity": {"model": "laplacian", "nu": 0.01},
                                    "geometry.kernel": "wendland_c2"})),
    ("hydrostatic_3d", dict(BOX, **{"effects.viscosity": {"model": "laplacian", "nu": 0.01, "kernel": "same"},
                                    "geometry.kernel": "poly6", "geometry.h_factor": 2.6})),
    ("hydrostatic_3d", dict(BOX, **{"effects.density.model": "summation", "effects.pressure.model": "adami",
                                    "effects.tensile": {"model": "artificial_stress"},
                                    "effects.eos.p_background": -500.0})),
]


@pytest.mark.parametrize("name,sets", MODELS, ids=[f"{n}-{'-'.join(f'{v}' for v in s.values()) or 'case'}"[:60]
                                                   for n, s in MODELS])
def test_compiled_3d_pair_loops_equal_the_numpy_terms(name, sets):
    fast = assert_paths_equal(name, sets, 3, lambda scene: 1e-5 if name.startswith("poiseuille") else 0.01)
    assert fast[0][0].shape[1] == 3


@pytest.mark.parametrize("name", sorted(JUDGE))
def test_judge_kernels_are_normalised_in_3d_and_equal_the_engines(name):
    """The judges' restated kernels in 3D: int W dV = 4 pi int r^2 W dr = 1 by quadrature (eq. 10.3),
    and W, dW/dr, d2W/dr2 equal to the engine's (reference/sph/smoothing.py) in 2D and 3D to round-off."""
    J, E, h = JUDGE[name], KERNELS[name], 0.7
    for d, surface in ((2, lambda r: 2 * np.pi * r), (3, lambda r: 4 * np.pi * r * r)):
        total = quad(lambda r: surface(r) * float(J.w(r, h, d)), 0, J.support * h, limit=200)[0]
        assert abs(total - 1) < 1e-10, f"{name} {d}D: int W dV = {total!r}, expected 1"
        r = np.linspace(0, 1.2 * J.support * h, 97)[1:]
        assert np.allclose(J.w(r, h, d), E.w(r, h, d), rtol=1e-13, atol=1e-15), f"{name} {d}D W"
        assert np.allclose(J.dw(r, h, d), E.dw(r, h, d), rtol=1e-13, atol=1e-15), f"{name} {d}D dW/dr"
        ddf = np.where(r / h < E.support, E._s(d) / h ** (d + 2) * E.ddf(r / h), 0.0)
        assert np.allclose(J.ddw(r, h, d), ddf, rtol=1e-12, atol=1e-12), f"{name} {d}D d2W/dr2"


def test_judge_kernels_refuse_a_dimension_they_do_not_restate():
    J = JUDGE["cubic_spline"]
    with pytest.raises(KeyError, match="4D"):
        J.w(0.1, 1.0, 4)


@pytest.mark.parametrize("box", [None, (0.62, 0.0, 0.55)])
def test_3d_pairs_match_all_pairs(box):
    """The binned search (10.2.5) in 3D with two periodic axes against the O(N^2) reference."""
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 0.6, (700, 3)) * [1.0, 1.0, 0.9]
    i, j, dx, r = pairs(x, 0.1, box)
    bi, bj, bdx, br = brute_pairs(x, 0.1, box)
    got, want = set(zip(i.tolist(), j.tolist())), set(zip(bi.tolist(), bj.tolist()))
    assert got == want and len(got) > 1000, f"{len(got ^ want)} pairs differ of {len(want)}"


H3, P3 = "sph.hydrostatic_3d", "sph.poiseuille_3d"
REFUSED = [  # (case, sets, the key the SceneError names, a word of its message)
    (P3, {"geometry.dx": 1e-6}, "geometry.dx", "memory budget"),
    (H3, {"geometry.depth": 0.0}, "geometry.depth", "3D layout"),
    (H3, {"geometry.depth": 0.53}, "geometry.depth", "whole number"),
    (H3, {"geometry.dimension": 4}, "geometry.dimension", "unknown value"),
    (H3, {"geometry.fluid_width": 0.7}, "geometry.fluid_width", "fit"),
    (H3, {"geometry.fluid_width": 0.2, "geometry.fluid_x": 0.4}, "geometry.fluid_x", "fit"),
    (H3, {"geometry.obstacle_height": 0.1}, "geometry.obstacle_width", "no width"),
    (H3, {"geometry.obstacle_width": 0.1, "geometry.obstacle_height": 0.1, "geometry.obstacle_depth": 0.1},
     "geometry.obstacle_x", "overlaps"),
    (H3, {"geometry.obstacle_width": 0.1, "geometry.obstacle_height": 0.1, "geometry.obstacle_depth": 0.1,
          "geometry.obstacle_x": 0.6, "geometry.width": 0.625, "geometry.fluid_width": 0.25}, "geometry.obstacle_x", "fit"),
    (P3, {"geometry.fluid_x": 0.1}, "geometry.fluid_x", "tank"),
    (P3, {"time.dt": 0.01}, "time.dt", "viscous"),
    (H3, {"time.dt": 0.01}, "time.dt", "CFL"),
    (H3, {"effects.transport": {"model": "adami2013", "p_background": 1.0}, "time.integrator": "velocity_verlet"},
     "effects.transport", "2D only"),
    (H3, {"initial.velocity": "taylor_green"}, "initial.velocity", "3D"),
    ("sph.hydrostatic", {"effects.gravity.gz": -1.0}, "effects.gravity.gz", "no z axis"),
    ("sph.hydrostatic", {"geometry.obstacle_width": 0.2}, "geometry.obstacle_width", "3D key"),
    (P3, {"geometry.dx": 5e-5, "geometry.width": 2.5e-4}, "geometry.width", "twice the kernel support"),
]


@pytest.mark.parametrize("name,sets,key,word", REFUSED, ids=[f"{n}-{k}-{w}" for n, _, k, w in REFUSED])
def test_3d_scene_refused_before_anything_is_built(name, sets, key, word, monkeypatch):
    """The runner's vet (resources, then the pre-flight limits) or the build refuses each with a
    SceneError naming the key; the memory refusal comes from counts alone (nothing allocated)."""
    from partival.validate.runner import vet
    monkeypatch.setenv("PARTIVAL_MEMORY_BUDGET", "1G")
    with pytest.raises(SceneError) as e:
        s = cases.load(name, quick=True).override(sets)
        vet(s)
        sph.build(s)
    assert e.value.key == key and word in str(e.value), str(e.value)


@pytest.mark.parametrize("sets", [{}, {"geometry.obstacle_width": 0.1, "geometry.obstacle_height": 0.15,
                                       "geometry.obstacle_depth": 0.2, "geometry.obstacle_x": 0.35,
                                       "geometry.obstacle_z": 0.1, "geometry.fluid_width": 0.3,
                                       "geometry.width": 0.6, "geometry.fluid_height": 0.3}])
def test_3d_tank_layout_counts_walls_and_obstacle(sets):
    """counts() (pre-flight, nothing built) equals the layout; the fluid sits dx/2 inside its block;
    the walls cover the kernel support on every closed side; the obstacle's particles fill its box."""
    s = cases.load(H3, quick=True).override(dict(sets, **{"geometry.dx": 0.05}))
    g = dict(s.geometry, wall_layers=3)
    L = build_layout(g)
    assert (len(L.fluid), len(L.walls)) == counts(g)
    dx = g["dx"]
    assert L.fluid.shape[1] == 3 and np.allclose(L.fluid.min(0), dx / 2)
    top = np.array([g["fluid_width"] or g["width"], g["fluid_height"] or g["height"], g["depth"]])
    assert np.allclose(L.fluid.max(0), top - dx / 2)
    lo, hi = L.walls.min(0), L.walls.max(0)
    assert np.allclose(lo, -2.5 * dx) and np.allclose(hi[[0, 2]], [g["width"] + 2.5 * dx, g["depth"] + 2.5 * dx])
    if g["obstacle_width"]:
        inside = np.all((L.walls > [0.35, 0, 0.1]) & (L.walls < [0.45, 0.15, 0.3]), axis=1)
        assert inside.sum() == 2 * 3 * 4


def test_3d_block_and_obstacle_snap_to_the_cells_whose_centres_lie_inside():
    """SPHERIC-like lengths that are not multiples of dx: the block and the obstacle hold exactly the
    lattice cells whose centres lie inside them (counts from arithmetic = the layout)."""
    s = cases.load(H3, quick=True).override({"geometry.dx": 0.05, "geometry.width": 1.0, "geometry.fluid_width": 0.33,
                                              "geometry.fluid_x": 0.61, "geometry.fluid_height": 0.27,
                                              "geometry.obstacle_x": 0.12, "geometry.obstacle_width": 0.161,
                                              "geometry.obstacle_height": 0.161, "geometry.obstacle_depth": 0.403,
                                              "geometry.obstacle_z": 0.04})
    g = dict(s.geometry, wall_layers=3)
    L = build_layout(g)
    assert (len(L.fluid), len(L.walls)) == counts(g)
    k = np.arange(40) * 0.05 + 0.025  # cell centres
    n = lambda lo, size: int(((k >= lo) & (k < lo + size)).sum())  # noqa: E731
    assert len(L.fluid) == n(0.61, 0.33) * n(0.0, 0.27) * n(0.0, 0.5)
    box = np.all((L.walls > 0) & (L.walls < [1.0, 0.5, 0.5]), axis=1)
    assert box.sum() == n(0.12, 0.161) * n(0.0, 0.161) * n(0.04, 0.403)
    assert np.all(L.fluid[:, 0] > 0.61) and np.all(L.fluid[:, 0] < 0.94)


def test_3d_channel_layout_and_trajectory_contract():
    """The channel is periodic in x and z between plates at y = 0, height; a short run's trajectory
    (N, 3) passes the SPH contract (validate/observables/contract.py)."""
    from partival.validate.observables.contract import check
    s = cases.load(P3, quick=True).override({"geometry.dx": 1e-4, "time.t_end": 0.005, "time.samples": 2})
    L = build_layout(dict(s.geometry, wall_layers=3))
    assert np.allclose(L.box, [s.geometry["width"], 0.0, s.geometry["depth"]], rtol=1e-12, atol=0)
    assert set(np.round(L.walls[:, 1] / 1e-4 - 0.5).astype(int)) == {-3, -2, -1, 10, 11, 12}
    tr = sph.simulate(s)
    assert tr.x.shape[1:] == (len(L.fluid), 3) and tr.v.shape == tr.x.shape
    check(s, tr)


def test_3d_lattice_mass_gives_rho0_by_summation():
    """m = rho0 / (the cubic lattice's kernel sum): the summed density (10.10) of the periodic box is rho0."""
    s = cases.load(H3, quick=True).override(dict(BOX, **{"effects.density.model": "summation"}))
    S, _, x0, v0, accel = sph.build(s)
    S.dt = sph.resolve_dt(s)
    accel(x0, v0)
    assert np.abs(S.rho / S.rho0 - 1).max() < 1e-12


# 2D results recorded before the 3D work (commit 2954179 on main; the same values bit for bit after it, by
# sha256 of t, x, v, rho, p): x summed over the last sample and p summed, numba and numpy paths
RECORDED_2D = [
    ("sph.dam_break", {"time.t_end": 0.05}, 674.6977762490784, -1885521.20552648),
    ("sph.couette", {"time.t_end": 0.03}, 0.19202338245693623, 8.277735139543552e-10),
    ("sph.hydrostatic", {"effects.walls": {"model": "repulsive", "D": 49.0}, "time.t_end": 0.05},
     99.5342975517412, 496487.2947153343),
]


@pytest.mark.parametrize("name,sets,xsum,psum", RECORDED_2D, ids=[r[0] for r in RECORDED_2D])
def test_the_2d_path_is_unchanged(name, sets, xsum, psum):
    s = cases.load(name, quick=True).override(dict(sets, **{"time.implementation": "numba"}))
    tr = sph.simulate(s)
    assert tr.x.shape[-1] == 2
    assert float(tr.x[-1].sum()) == pytest.approx(xsum, rel=1e-13, abs=0)
    assert float(tr.fields["p"][-1].sum()) == pytest.approx(psum, rel=1e-9, abs=1e-18)


def test_3d_observables_measure_in_3d_or_refuse():
    """The kernel-interpolation judges (10.3-10.5) on the cubic lattice of a 3D periodic box: partition of unity
    and gradient consistency to round-off, the interpolant of sin(2 pi x) cos(2 pi y) to the kernel's h^2 error;
    min_spacing in the 3D box; wall_gap refuses a box (the tank's measure)."""
    from partival.validate.observables import Unmeasurable, observe
    s = cases.load("sph.kernels").override({"geometry.dimension": 3, "geometry.dx": 0.0625, "geometry.depth": 0.5,
                                            "geometry.height": 0.5, "geometry.width": 0.5})
    tr = sph.simulate(s)
    assert observe("partition_of_unity_error", tr, s) < 1e-13
    assert observe("gradient_consistency_error", tr, s) < 1e-12
    # the smoothing error of a plane wave: 1 - W^(|k|), the kernel's 3D Fourier transform at |k| = sqrt(2) 2 pi / L
    h, q = tr.meta["h"], np.sqrt(2) * 2 * np.pi / 0.5
    K = JUDGE["cubic_spline"]
    what = quad(lambda r: 4 * np.pi * r * r * float(K.w(r, h, 3)) * np.sinc(q * r / np.pi), 0, 2 * h)[0]
    e = observe("interpolation_error", tr, s)
    assert e == pytest.approx(1 - what, rel=0.05), f"interpolation error {e:.4g}, smoothing 1 - W^ = {1 - what:.4g}"
    assert observe("min_spacing", tr, s) == pytest.approx(1.0, abs=1e-6)
    with pytest.raises(Unmeasurable, match="tank"):
        observe("wall_gap", tr, s)


def test_lammps_translation_in_3d():
    """The 3D scene's LAMMPS script: dimension 3, the tank's three boundary flags, no enforce2d, the particles
    with their z in the data file, gravity along -y; a 3D channel stays n/a with its reason."""
    from partival.validate.adapters import lammps_sph
    s = cases.load("sph.hydrostatic_3d_lammps", quick=True)
    assert lammps_sph.supports(s) is None
    cmds, nf, *_ = lammps_sph.build_script(s)
    assert "dimension 3" in cmds and "boundary f f f" in cmds and not any("enforce2d" in c for c in cmds)
    assert any(c.startswith("fix grav fluid gravity 9.81 vector 0.0 -1.0 0.0") for c in cmds), cmds
    data = next(c for c in cmds if c.startswith("read_data")).split()[1]
    atoms = [line.split() for line in open(data).read().split("Atoms # sph")[1].strip().splitlines()]
    z = np.array([float(a[7]) for a in atoms[:nf]])
    assert len(atoms[0]) == 8 and np.allclose([z.min(), z.max()], [0.0625 / 2, 0.5 - 0.0625 / 2])
    assert "tait" in lammps_sph.supports(cases.load(P3))


def test_3d_benchmark_runs_in_quick_mode():
    """The 3D dam-break benchmark at its two quick sizes: rows per engine present (or noted n/a), the ratio
    reference / peer and the scaling exponent filled (no time asserted: benchmarks are never timed tests)."""
    from partival.validate.benchmarks.sph3d import sph_dam_break_3d
    out = sph_dam_break_3d(quick=True)
    sizes = sorted({r["size"] for r in out["rows"]})
    assert len(sizes) == 2
    for size in sizes:
        block = [r for r in out["rows"] if r["size"] == size]
        assert block[0]["engine"].startswith("reference") and block[0]["reference_over_this"] == 1.0
        assert len(block) + sum("n/a" in n for n in out["notes"]) == 2
        assert all(r["particle_steps_per_s"] > 0 and r["particles"] == block[0]["particles"] for r in block)
        assert all(r["reference_over_this"] * r["ratio_to_reference"] == pytest.approx(1.0) for r in block)
    assert all(np.isfinite(r["scaling_exponent"]) for r in out["rows"] if r["size"] == out["rows"][-1]["size"])


def test_the_large_3d_benchmark_runs_at_given_sizes(monkeypatch):
    """large() (the 1e5 and 1e6 measurement docs/sph.md quotes) at the quick sizes: the same harness, a
    row per engine and size, the scaling exponent on the larger (no time asserted)."""
    from partival.validate.benchmarks import sph3d
    monkeypatch.setattr(sph3d, "LARGE", sph3d.QUICK)
    rows = sph3d.large(repeats=1)
    assert sorted({r["particles"] for r in rows}) == [8 ** 3, 12 ** 3]
    assert rows[0]["engine"].startswith("reference")
    assert all(np.isfinite(r["scaling_exponent"]) for r in rows if r["particles"] == 12 ** 3)


def test_3d_dam_break_onto_an_obstacle_keeps_the_fluid_out_of_it():
    """A coarse SPHERIC-like 3D dam break: the block at the tank's far end (fluid_x), a box obstacle on the
    floor in its path; over 0.5 s the surge reaches the obstacle and no fluid particle enters it or leaves the
    tank (wall_gap > 0 with the obstacle's box), every value finite."""
    from partival.validate.observables import observe
    s = cases.load("sph.dam_break").override({
        "geometry.dimension": 3, "geometry.dx": 0.1, "geometry.width": 3.2, "geometry.height": 1.0,
        "geometry.depth": 1.0, "geometry.fluid_x": 2.0, "geometry.fluid_width": 1.2, "geometry.fluid_height": 0.6,
        "geometry.obstacle_x": 1.1, "geometry.obstacle_z": 0.3, "geometry.obstacle_width": 0.16,
        "geometry.obstacle_height": 0.16, "geometry.obstacle_depth": 0.4, "effects.eos.c0": 25.0,
        "time.t_end": 0.5, "time.samples": 5})
    tr = sph.simulate(s)
    assert np.isfinite(tr.x).all() and np.isfinite(tr.fields["p"]).all()
    assert tr.x[-1, :, 0].min() < 1.1 + 0.16, "the surge should have reached the obstacle by 0.5 s"
    assert observe("wall_gap", tr, s) > 0.1
