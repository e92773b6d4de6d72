"""The 3D SPH experiments' judges (validate/observables/sph_experiments.py) on synthetic runs: the
SPHERIC Test 2 data and probes, the deviation norm, a drop's wetted radius, the drop layout and
the spreading correlations."""
from types import SimpleNamespace

import numpy as np
import pytest

from partival.reference.schema import SceneError
from partival.reference.sph.drop3d import drop_layout
from partival.reference.trajectory import Trajectory
from partival.validate.analytic import sph_experiments as ex
from partival.validate.observables import sph_experiments as ob
from partival.validate.observables import Unmeasurable

# the SPHERIC tank at dx = 0.05 (lengths as the layout snaps them; the probes follow the layout)
G = dict(kind="tank", dimension=3, dx=0.05, width=3.2, height=1.0, depth=1.0, fluid_width=1.25, fluid_height=0.55,
         obstacle_x=2.4, obstacle_z=0.3, obstacle_width=0.15, obstacle_height=0.15, obstacle_depth=0.4)


def scene(**g):
    return SimpleNamespace(geometry=dict(G, **g), path="synthetic.toml", method="sph", effects={})


def run(t, x, p=None, dx=0.05):
    S, N = x.shape[:2]
    rho = np.full((S, N), 1000.0)
    return Trajectory(np.asarray(t, float), x, np.zeros_like(x), None,
                      fields=dict(p=np.zeros((S, N)) if p is None else p, rho=rho),
                      meta=dict(dx=dx, h=1.3 * dx, kernel="cubic_spline", mass=1000.0 * dx**3))


def test_data_is_the_published_series():
    d = ex.spheric_test2()
    assert len(d["t"]) == 7395 and np.all(np.diff(d["t"]) > 0)
    assert d["t"][-1] == pytest.approx(7.394, abs=1e-3)
    k = np.argmax(d["P1"])
    assert d["P1"][k] == pytest.approx(11240, rel=1e-3) and d["t"][k] == pytest.approx(0.415, abs=2e-3)
    assert d["H4"][0] == pytest.approx(0.547, abs=1e-3)  # the reservoir's gauge starts at the 0.55 m level
    # the gauges wet in the order of their distance from the door: H3 (0.50 m from it), H2, then H1
    # behind the box; this is what fixes the labels (PROVENANCE-sph.md)
    wet = {k: d["t"][np.argmax(d[k] > 0.02)] for k in ("H1", "H2", "H3")}
    assert wet["H3"] < wet["H2"] < wet["H1"]
    assert wet["H3"] == pytest.approx(0.218, abs=2e-3)


def test_window_mean():
    t = np.linspace(0, 1, 1001)
    assert ex.window_mean(t, 3 * t, [0.5], 0.1)[0] == pytest.approx(1.5)
    y = np.where(t < 0.5, 0.0, 1.0)
    assert ex.window_mean(t, y, [0.5], 0.1)[0] == pytest.approx(51 / 101)
    # no measured point in the window: interpolation
    assert ex.window_mean(t, 3 * t, [0.5005], 1e-5)[0] == pytest.approx(1.5015)


def test_probes_follow_the_layout():
    pr = ex.spheric_probes(G)
    assert pr["H2"] == pytest.approx((3.2 - 0.992, 0.0, 0.5))
    assert pr["P1"] == pytest.approx((2.4, 0.021, 0.5)) and pr["P4"] == pytest.approx((2.4, 0.141, 0.5))
    assert pr["P5"] == pytest.approx((2.421, 0.15, 0.5)) and pr["P8"] == pytest.approx((2.541, 0.15, 0.5))


def _column(x0, z0, height, dx):
    """A 3 x 3 column of lattice particles centred on (x0, z0) up to `height` (whole rows)."""
    rows = int(round(height / dx))
    i, j, k = np.meshgrid([-1, 0, 1], np.arange(rows), [-1, 0, 1], indexing="ij")
    return np.column_stack([x0 + i.ravel() * dx, (j.ravel() + 0.5) * dx, z0 + k.ravel() * dx])


def test_gauge_height_is_the_column_top():
    dx = 0.05
    x = _column(3.2 - 0.992, 0.5, 0.30, dx)[None]
    h = ob.gauge_heights(run([0.0], x), scene())
    assert h["H2"][0] == pytest.approx(0.30)
    assert h["H1"][0] == 0.0 and h["H3"][0] == 0.0  # dry


def _half_space(face, dx, n=6):
    """Lattice particles filling the block in front of the box face x < face (n rows deep)."""
    i, j, k = np.meshgrid(np.arange(n), np.arange(8), np.arange(-6, 7), indexing="ij")
    return np.column_stack([face - (i.ravel() + 0.5) * dx, (j.ravel() + 0.5) * dx, 0.5 + k.ravel() * dx])


def test_sensor_pressure_shepard():
    dx = 0.05
    x = _half_space(2.4, dx)
    p = np.full(len(x), 5000.0)
    out = ob.sensor_pressures(run([0.0], x[None], p[None]), scene())
    assert out["P1"][0] == pytest.approx(5000.0)  # uniform field: exact
    assert out["P5"][0] == 0.0 or out["P5"][0] == pytest.approx(5000.0)
    # a linear field away from the floor is reproduced to the support's asymmetry (first order)
    plin = 1000 * 9.81 * (0.4 - x[:, 1])
    out = ob.sensor_pressures(run([0.0], x[None], plin[None]), scene())
    assert out["P3"][0] == pytest.approx(1000 * 9.81 * (0.4 - 0.101), rel=0.05)
    # dry: nothing near the sensor
    far = x + np.array([-2.0, 0.0, 0.0])
    assert ob.sensor_pressures(run([0.0], far[None], p[None]), scene())["P1"][0] == 0.0


def test_deviation_norm():
    d = ex.spheric_test2()
    t = np.arange(0.0, 1.0 + 1e-9, 0.01)
    exact = ex.window_mean(d["t"], d["H2"], t, 0.01)
    assert ob.deviation(t, exact, "H2") == pytest.approx(0.0, abs=1e-12)
    scale = ex.peak("H2", 0.01)  # the whole record's: H2's peak 0.34 m comes at 1.79 s
    assert scale == pytest.approx(0.34, abs=0.01)
    assert ob.deviation(t, exact + 0.01, "H2") == pytest.approx(0.01 / scale)
    with pytest.raises(Unmeasurable, match="fewer than 3"):
        ob.deviation(np.array([0.0, 0.01]), np.zeros(2), "H2")


def test_height_deviation_end_to_end():
    """A synthetic run whose columns at the gauges rise and fall as the measurement (whole
    rows of dx) deviates by at most the rounding, dx/2 over each gauge's peak."""
    dx = 0.05
    d = ex.spheric_test2()
    t = np.arange(0.0, 2.0 + 1e-9, 0.02)
    pr = ex.spheric_probes(G)
    cols = []
    for k in ("H1", "H2", "H3", "H4"):
        e = ex.window_mean(d["t"], d[k], t, 0.02)
        cols.append([_column(pr[k][0], 0.5, max(h, 0), dx) for h in e])
    n = max(len(c) for gauge in cols for c in gauge)
    x = np.full((len(t), 4 * n, 3), -10.0)  # unused particles far outside
    for g, gauge in enumerate(cols):
        for s, c in enumerate(gauge):
            x[s, g * n: g * n + len(c)] = c
    dev = ob.spheric_height_deviation(run(t, x), scene())
    bound = np.mean([0.5 * dx / ex.peak(k, 0.02) for k in ("H1", "H2", "H3", "H4")])
    assert 0 < dev <= bound


def test_needs_name_what_is_missing():
    assert ob._tank3d(scene()) is None and ob._obstacle(scene()) is None
    assert "3D tank" in ob._tank3d(scene(dimension=2))
    assert "obstacle" in ob._obstacle(scene(obstacle_width=0.0))
    assert "drop" in ob._drop_scene(scene())


def test_wetted_radius_of_a_disc():
    dx, Rw = 0.001, 0.02
    i, k = np.meshgrid(np.arange(-30, 31), np.arange(-30, 31), indexing="ij")
    disc = np.column_stack([i.ravel() * dx, np.full(i.size, dx / 2), k.ravel() * dx])
    disc = disc[np.hypot(disc[:, 0], disc[:, 2]) <= Rw]
    above = disc + np.array([0.0, 0.01, 0.0])  # the same particles, not touching
    x = np.stack([above, disc])
    r = ob.wetted_radius(run([0.0, 1.0], x, dx=dx), scene())
    assert r[0] == 0.0 and r[1] == pytest.approx(Rw, rel=0.03)
    R = (3 * len(disc) / (4 * np.pi)) ** (1 / 3) * dx  # the radius of the particles' volume
    s = scene(drop_radius=0.01)
    assert ob.drop_spreading_factor(run([0.0, 1.0], x, dx=dx), s) == pytest.approx(Rw / R, rel=0.03)
    # against the viscous regime: Re = 2 R V / nu = 2 * 0.01 * 1.6 / 1e-3 = 32, 0.87 * 32^(1/5) = 1.74
    s = scene(drop_radius=0.01, drop_speed=1.6)
    s.effects = {"viscosity": SimpleNamespace(model="morris", params={"nu": 1e-3})}
    beta = ob.drop_spreading_factor(run([0.0, 1.0], x, dx=dx), s)
    assert ob.drop_spreading_error(run([0.0, 1.0], x, dx=dx), s) == pytest.approx(abs(beta / 1.74 - 1), rel=1e-12)
    assert ob._viscous_drop(s) is None
    assert "viscosity" in ob._viscous_drop(scene(drop_radius=0.01, drop_speed=1.6))
    assert "drop_speed" in ob._viscous_drop(scene(drop_radius=0.01, drop_speed=0.0))
    assert "drop" in ob._viscous_drop(scene())


def test_drop_layout():
    g = dict(dx=0.001, width=0.04, depth=0.04, drop_radius=0.0065, drop_height=0.0005)
    fluid, walls = drop_layout(g, 3)
    assert len(fluid) == pytest.approx(4 / 3 * np.pi * 6.5**3, rel=0.06)  # lattice points in the ball
    assert 0.0005 <= fluid[:, 1].min() <= 0.0005 + 0.001 + 1e-12
    assert fluid.mean(0) == pytest.approx([0.02, 0.0005 + 0.0065, 0.02], abs=1e-4)
    assert len(walls) == 40 * 40 * 3 and walls[:, 1].max() == pytest.approx(-0.0005)
    # no fluid particle nearer than a spacing to another or to the floor's top row
    from scipy.spatial import cKDTree
    d, _ = cKDTree(np.vstack([fluid, walls])).query(fluid, k=2)
    assert d[:, 1].min() == pytest.approx(0.001)
    for bad, key in ((dict(drop_radius=0.0005), "drop_radius"), (dict(drop_radius=0.03), "drop_radius"),
                     (dict(width=0.0405), "width")):
        with pytest.raises(SceneError, match=key):
            drop_layout(dict(g, **bad), 3, "drop.toml")


def test_spreading_correlations():
    assert ex.pasandideh_fard(np.inf, 100.0) == pytest.approx(100**0.25 / 2)
    # We = 100, Re = 1e4, theta = 90 deg: sqrt(112 / (3 + 4))
    assert ex.pasandideh_fard(100.0, 1e4) == pytest.approx(np.sqrt(112 / 7))
    assert ex.clanet_capillary(16.0) == pytest.approx(1.8)
    assert ex.viscous_spreading(32.0) == pytest.approx(0.87 * 2)
