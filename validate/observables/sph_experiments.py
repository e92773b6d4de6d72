"""Observables of the 3D SPH cases judged against experiment: the SPHERIC Test 2 probes (water
heights and box pressures against Kleefsman et al. 2005's measurements) and a drop's largest
spreading. Axes as the 3D layouts': x along the tank, y up (gravity gy), z across; x, v
(S, N, 3), fields["p"], fields["rho"] (S, N); meta dx, h, kernel, mass (the run's)."""
from __future__ import annotations

import numpy as np

from ..analytic import sph_experiments as ex
from ..analytic.sph_kernels import kernel
from ..needs import value_at
from . import Unmeasurable, observable
from .sph import _dx, _meta

M = "sph"


def _number(scene, key) -> float:
    """The scene's number at a dotted key; 0 where it has none (a schema without the key)."""
    v = value_at(scene, key)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else 0.0


def _tank3d(scene):
    """What the SPHERIC probes need of the layout: a 3D tank (a sentence), or None."""
    if _number(scene, "geometry.dimension") != 3 or value_at(scene, "geometry.kind") != "tank":
        return "a 3D tank (geometry.dimension = 3, kind = 'tank')"
    return None


def _obstacle(scene):
    """What the SPHERIC pressure sensors and gauges need: the box (a sentence), or None."""
    return None if _number(scene, "geometry.obstacle_width") > 0 else "the box obstacle (geometry.obstacle_width > 0)"


SPHERIC = {"geometry.dimension": _tank3d, "geometry.obstacle_width": _obstacle}


def _drop_scene(scene):
    """What a drop's spreading needs: geometry.drop_radius > 0 (a sentence), or None."""
    return None if _number(scene, "geometry.drop_radius") > 0 else "a drop (geometry.drop_radius > 0)"


def gauge_heights(traj, scene) -> dict:
    """name -> (S,) water height at each gauge H1-H4, m: the highest fluid particle whose
    centre lies within dx of the gauge's vertical in x and z, plus dx/2 (its top; the sensor
    of the AQUAgpusph SPHERIC example, h_sensor.cl, with a window of dx instead of 2 dx); 0
    where no particle is there (dry)."""
    dx = _dx(traj, scene)
    x = traj.x
    out = {}
    for name, (xg, _, zg) in ex.spheric_probes(scene.geometry).items():
        if name[0] != "H":
            continue
        near = (np.abs(x[..., 0] - xg) <= dx) & (np.abs(x[..., 2] - zg) <= dx)
        top = np.where(near, x[..., 1], -np.inf).max(-1)
        out[name] = np.where(np.isfinite(top), top + dx / 2, 0.0)
    return out


def _lattice_fill(K, h, dx):
    """sum_k f(|k| dx / h) over the full cubic lattice: the Shepard denominator of a point deep
    inside the fluid, in units of dx^3 sigma / h^3 (the kernel's normalisation cancels)."""
    n = int(np.ceil(K.support * h / dx)) + 1
    k = np.arange(-n, n + 1) * dx
    X, Y, Z = np.meshgrid(k, k, k, indexing="ij")
    q = np.sqrt(X * X + Y * Y + Z * Z) / h
    return float(np.where(q < K.support, K.f(np.minimum(q, K.support)), 0.0).sum())


def sensor_pressures(traj, scene) -> dict:
    """name -> (S,) pressure at each sensor P1-P8, Pa: the Shepard average of the fluid
    particles' p with the run's kernel at the sensor's point on the box, sum_j p_j V_j W_j /
    sum_j V_j W_j; 0 (dry, atmospheric) where the kernel sees less than a tenth of the fill of a
    point on a wetted wall (half of a point inside the fluid)."""
    why = "the SPHERIC pressure sensors"
    try:
        K = kernel(_meta(traj, "kernel", why))
    except KeyError as err:
        raise Unmeasurable(str(err.args[0])) from None
    h, dx, m = _meta(traj, "h", why), _dx(traj, scene), _meta(traj, "mass", why)
    p, rho = traj.fields["p"], traj.fields["rho"]
    wet = 0.1 * 0.5 * _lattice_fill(K, h, dx) * dx**3
    out = {}
    for name, pos in ex.spheric_probes(scene.geometry).items():
        if name[0] != "P":
            continue
        q = np.sqrt(((traj.x - np.asarray(pos)) ** 2).sum(-1)) / h
        f = np.where(q < K.support, K.f(np.minimum(q, K.support)), 0.0) * m / rho  # V_j f(q_j), m^3
        s = f.sum(-1)
        out[name] = np.where(s > wet, (f * p).sum(-1) / np.where(s > 0, s, 1.0), 0.0)
    return out


def signals(traj, scene) -> dict:
    """The run's twelve SPHERIC signals (gauge_heights and sensor_pressures), name -> (S,)."""
    return {**sensor_pressures(traj, scene), **gauge_heights(traj, scene)}


def deviation(t, sim, name):
    """Normalised rms deviation of a run's signal sim (S,) at its sample times t from the measured
    one: sqrt(mean_k (sim_k - exp_k)^2) / peak over the samples 0 < t_k <= the last measured time,
    exp_k the measurement averaged over the run's sampling interval around t_k, peak the largest
    |measurement| so averaged over the whole record (so that a gauge still dry in the run's window
    is not judged against its noise)."""
    data = ex.spheric_test2()
    keep = (t > 0) & (t <= data["t"][-1])
    if keep.sum() < 3:
        raise Unmeasurable(f"spheric deviation {name}: fewer than 3 samples inside the measured 0 ... "
                           f"{data['t'][-1]:.3g} s")
    tk = t[keep]
    width = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    e = ex.window_mean(data["t"], data[name], tk, width)
    scale = ex.peak(name, width)
    return float(np.sqrt(np.mean((sim[keep] - e) ** 2)) / scale)


def _register(name):
    @observable(f"spheric_{name}_deviation", method=M, needs=SPHERIC)
    def one(traj, scene) -> float:
        s = signals(traj, scene)[name]
        return deviation(traj.t, s, name)
    one.__doc__ = (f"Normalised rms deviation of {name} from the SPHERIC Test 2 measurement over the run "
                   "(deviation(); the probe as in gauge_heights / sensor_pressures).")
    return one


for _name in ex.SIGNALS:
    _register(_name)


@observable("spheric_height_deviation", method=M, needs=SPHERIC)
def spheric_height_deviation(traj, scene) -> float:
    """Mean over the four gauges H1-H4 of the normalised rms deviation from the measurement."""
    h = gauge_heights(traj, scene)
    return float(np.mean([deviation(traj.t, h[k], k) for k in ("H1", "H2", "H3", "H4")]))


@observable("spheric_pressure_deviation", method=M, needs=SPHERIC)
def spheric_pressure_deviation(traj, scene) -> float:
    """Mean over the sensors of the box's face towards the water, P1-P4 (the impact; the top's
    P5-P8 read only after 1.4 s), of the normalised rms deviation from the measurement."""
    p = sensor_pressures(traj, scene)
    return float(np.mean([deviation(traj.t, p[k], k) for k in ("P1", "P2", "P3", "P4")]))


@observable("spheric_impact_time_error", method=M, needs=SPHERIC)
def spheric_impact_time_error(traj, scene) -> float:
    """|t_sim - t_exp| of the impact on the box, s: the first time P1 exceeds half of its
    measured peak (the measurement: 0.40 s); the run's sampling interval bounds its resolution."""
    data = ex.spheric_test2()
    half = 0.5 * data["P1"].max()
    t_exp = float(data["t"][np.argmax(data["P1"] > half)])
    p = sensor_pressures(traj, scene)["P1"]
    if not (p > half).any():
        raise Unmeasurable(f"spheric_impact_time_error: P1 never exceeds {half:.4g} Pa (half the measured "
                           f"peak) in the run's {traj.t[-1]:.3g} s")
    return abs(float(traj.t[np.argmax(p > half)]) - t_exp)


# --- a drop's spreading -----------------------------------------------------------------------

def wetted_radius(traj, scene) -> np.ndarray:
    """r (S,) = sqrt(2 <rho^2>) of the fluid particles in the layer next to the floor y = 0
    (centres below dx), rho the distance from the vertical through the drop's centre of mass:
    the radius of the uniform disc with that second moment, as the DEM drop's spreading_radius;
    0 before the drop touches, m."""
    dx = _dx(traj, scene)
    x = traj.x
    c = x.mean(1)
    low = x[..., 1] < dx
    rho2 = (x[..., 0] - c[:, None, 0]) ** 2 + (x[..., 2] - c[:, None, 2]) ** 2
    n = low.sum(1)
    return np.sqrt(2 * np.where(n > 0, (rho2 * low).sum(1) / np.maximum(n, 1), 0.0))


@observable("drop_spreading_factor", method=M, needs={"geometry.drop_radius": _drop_scene})
def drop_spreading_factor(traj, scene) -> float:
    """beta_max = D_max / D0: the largest wetted radius over the drop's radius, that of the ball
    of its particles' volume, R = (3 N / (4 pi))^(1/3) dx (the lattice points inside a ball of
    radius drop_radius are a few percent fewer or more than its volume holds)."""
    R = (3 * traj.x.shape[1] / (4 * np.pi)) ** (1 / 3) * _dx(traj, scene)
    return float(wetted_radius(traj, scene).max() / R)


def _viscous_drop(scene):
    """What the viscous-regime correlation needs besides the drop: a kinematic viscosity
    (effects.viscosity.nu > 0, Morris's), a sentence, or None."""
    missing = _drop_scene(scene)
    if missing:
        return missing
    if _number(scene, "geometry.drop_speed") <= 0:
        return "a drop thrown at the plate (geometry.drop_speed > 0: Re = 0 has no spreading)"
    return None if _number(scene, "effects.viscosity.nu") > 0 else \
        "a kinematic viscosity (effects.viscosity.nu > 0: the Morris viscosity)"


@observable("drop_spreading_error", method=M, needs={"geometry.drop_radius": _viscous_drop})
def drop_spreading_error(traj, scene) -> float:
    """|beta_max / (0.87 Re^(1/5)) - 1|: drop_spreading_factor against the viscous regime's
    correlation (Clanet et al. 2004; Roisman 2009's prefactor), Re = 2 R V / nu of the scene's
    drop_radius, drop_speed and viscosity (the error a work-precision study plots)."""
    Re = (2 * _number(scene, "geometry.drop_radius") * _number(scene, "geometry.drop_speed")
          / _number(scene, "effects.viscosity.nu"))
    return abs(drop_spreading_factor(traj, scene) / float(ex.viscous_spreading(Re)) - 1.0)
