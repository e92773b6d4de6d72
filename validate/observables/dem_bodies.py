"""Observables of the DEM bodies of Problem 9.2, from positions and velocities only (so every
engine's trajectory gives them): the body's impact (restitution, contact time, compression),
its angular momentum in flight, the energy budget, and a fluid drop's spreading.

The floor is the scene's first wall plane; the body's gap is the distance from its lowest
sphere surface to it. Between samples outside the contact only gravity acts, so the centre-of-
mass velocity at the contact's start and end is the sampled one moved along by g exactly.
"""
from __future__ import annotations

import numpy as np

from . import Unmeasurable, observable
from ..analytic import dem_bodies as ref

M = "dem"


def _floor(scene):
    """(axis, position, sign) of the floor: the first wall plane."""
    w = scene.effects["wall"].params["planes"][0]
    return "xyz".index(w["axis"]), float(w["position"]), 1.0 if w.get("side", "lo") == "lo" else -1.0


def centre(traj):
    """(x_cm (S, 3), v_cm (S, 3), M kg) of all the particles."""
    m = traj.fields["mass"]
    Mt = float(m.sum())
    return (m[None, :, None] * traj.x).sum(1) / Mt, (m[None, :, None] * traj.v).sum(1) / Mt, Mt


def _gravity_along(scene, a, sg) -> float:
    """Acceleration of free flight along the floor normal, m/s^2."""
    g = scene.effects.get("gravity")
    return -sg * g.params["g"] if g is not None and "xyz".index(g.params["axis"]) == a else 0.0


def contact_interval(traj, scene):
    """(t_start, t_end, k_before, k_after): first touch of the floor and the last loss of
    contact, linearly interpolated between samples; k_before / k_after the samples just
    outside. ValueError when the body never touches or is still on the floor at t_end."""
    a, pos, sg = _floor(scene)
    gap = np.min(sg * (traj.x[:, :, a] - pos) - traj.fields["radius"][None, :], axis=1)
    on = np.nonzero(gap <= 0)[0]
    if len(on) == 0:
        raise Unmeasurable("the body never touches the floor")
    k1, k2 = on[0], on[-1] + 1
    if k2 >= len(gap) or k1 == 0:
        raise Unmeasurable("the body is on the floor at the first or the last sample")
    cross = lambda i, j: traj.t[i] + (traj.t[j] - traj.t[i]) * gap[i] / (gap[i] - gap[j])
    return cross(k1 - 1, k1), cross(k2 - 1, k2), k1 - 1, k2


def impact_speeds(traj, scene):
    """(v_in, v_out): normal centre-of-mass speeds into the floor at the touch and away from it
    at the release, m/s."""
    a, _, sg = _floor(scene)
    t1, t2, kb, ka = contact_interval(traj, scene)
    _, v, _ = centre(traj)
    g = _gravity_along(scene, a, sg)
    vin = -(sg * v[kb, a] + g * (t1 - traj.t[kb]))
    vout = sg * v[ka, a] - g * (t2 - traj.t[ka])
    return float(vin), float(vout)


@observable("body_restitution", method=M)
def body_restitution(traj, scene) -> float:
    """e = v_out / v_in of the body's centre of mass."""
    vin, vout = impact_speeds(traj, scene)
    return vout / vin


@observable("body_inelasticity", method=M)
def body_inelasticity(traj, scene) -> float:
    """1 - e of the body's centre of mass (Brilliantov et al. 1996: proportional to v^(1/5))."""
    return 1.0 - body_restitution(traj, scene)


@observable("body_inelasticity_error", method=M)
def body_inelasticity_error(traj, scene) -> float:
    """|(1 - e) - (1 - e)_Brilliantov| / (1 - e)_Brilliantov (leading order)."""
    d = ref.brilliantov_deficit(scene)
    return abs(body_inelasticity(traj, scene) - d) / d


@observable("body_restitution_error", method=M)
def body_restitution_error(traj, scene) -> float:
    """|e - e_Hertz| / e_Hertz (the elastic Hertz sphere with gravity: e = 1)."""
    e = ref.body_restitution(scene)
    return abs(body_restitution(traj, scene) - e) / e


@observable("body_contact_time", method=M)
def body_contact_time(traj, scene) -> float:
    """From the first touch of the floor to the last release, s."""
    t1, t2, _, _ = contact_interval(traj, scene)
    return float(t2 - t1)


@observable("body_contact_time_error", method=M)
def body_contact_time_error(traj, scene) -> float:
    """|t_c - t_c,Hertz| / t_c,Hertz for the body's Hertz sphere (validate/analytic/dem_bodies.py)."""
    tc = ref.body_contact_time(scene)
    return abs(body_contact_time(traj, scene) - tc) / tc


@observable("body_compression", method=M)
def body_compression(traj, scene) -> float:
    """Largest approach of the centre of mass to the floor past the first touch: the distance
    from the centre to the lowest sphere surface at t = 0 minus the least centre height, m."""
    a, pos, sg = _floor(scene)
    x, _, _ = centre(traj)
    h = sg * (x[:, a] - pos)
    reach = h[0] - np.min(sg * (traj.x[0, :, a] - pos) - traj.fields["radius"])
    return float(reach - h.min())


@observable("body_compression_error", method=M)
def body_compression_error(traj, scene) -> float:
    """|delta_max - delta_max,Hertz| / delta_max,Hertz."""
    d = ref.body_compression(scene)
    return abs(body_compression(traj, scene) - d) / d


def angular_momentum(traj) -> np.ndarray:
    """L (S, 3) about the centre of mass: sum m (x - x_cm) x (v - v_cm) + 2/5 m R^2 w, kg m^2/s."""
    m, R = traj.fields["mass"], traj.fields["radius"]
    x, v, _ = centre(traj)
    L = np.sum(m[None, :, None] * np.cross(traj.x - x[:, None], traj.v - v[:, None]), axis=1)
    if "omega" in traj.fields:
        L = L + np.sum((0.4 * m * R * R)[None, :, None] * traj.fields["omega"], axis=1)
    return L


@observable("body_angular_momentum_error", method=M)
def body_angular_momentum_error(traj, scene) -> float:
    """max_t |L(t) - L(0)| / |L(0)| about the centre of mass (conserved in flight)."""
    L = angular_momentum(traj)
    return float(np.max(np.linalg.norm(L - L[0], axis=1)) / np.linalg.norm(L[0]))


@observable("body_orientation", method=M)
def body_orientation(traj, scene) -> float:
    """The vertical component of the unit vector from the centre of mass to sphere 0 at the
    last sample: a number that follows the body's rotation (for comparing engines)."""
    x, _, _ = centre(traj)
    r = traj.x[-1, 0] - x[-1]
    return float(r[2] / np.linalg.norm(r))


@observable("body_trajectory_difference", method=M, pair=True)
def body_trajectory_difference(traj, other, scene) -> float:
    """max_t,i |x_i(t) - x_i,other(t)| / (smallest sphere radius): this run against the
    `against` engine's run of the same scene, sample by sample."""
    if other.x.shape != traj.x.shape:
        raise Unmeasurable(f"the other run sampled {other.x.shape[0]} states of {other.x.shape[1]} "
                           f"spheres, this one {traj.x.shape[0]} of {traj.x.shape[1]}")
    return float(np.max(np.abs(traj.x - other.x)) / traj.fields["radius"].min())


def budget(traj) -> dict:
    """{part: (S,)} of the run's energy budget, J (engines that record it)."""
    out = {k[7:]: v for k, v in traj.fields.items() if k.startswith("energy_")}
    if not out:
        raise Unmeasurable(f"{traj.meta.get('engine', 'this engine')} records no energy budget")
    return out


@observable("energy_budget_error", method=M)
def energy_budget_error(traj, scene) -> float:
    """max_t |kinetic + gravitational + stored + dissipated - (the same at t = 0)| / max_t kinetic:
    the energy the integration created or lost, against the impact energy."""
    b = budget(traj)
    total = sum(b.values())
    return float(np.max(np.abs(total - total[0])) / np.max(b["kinetic"]))


@observable("dissipated_fraction", method=M)
def dissipated_fraction(traj, scene) -> float:
    """Work of the dashpots by t_end over the largest kinetic energy."""
    b = budget(traj)
    return float(b["dissipated"][-1] / np.max(b["kinetic"]))


def spreading_radius(traj, scene) -> np.ndarray:
    """r (S,) = sqrt(2 <rho^2>) of the spheres at the floor (their surface within a tenth of the
    smallest radius of it, as their contacts chatter; rho the distance from
    the vertical through the centre of mass): the radius of the uniform disc with that second
    moment, the wetted radius of a drop whose touching spheres fill a disc; 0 when none, m."""
    a, pos, sg = _floor(scene)
    x, _, _ = centre(traj)
    R = traj.fields["radius"][None, :]
    low = sg * (traj.x[:, :, a] - pos) - R < 0.1 * float(R.min())
    other = [b for b in range(3) if b != a]
    rho2 = np.sum((traj.x[:, :, other] - x[:, None, other]) ** 2, axis=-1)
    n = low.sum(1)
    return np.sqrt(2 * np.where(n > 0, (rho2 * low).sum(1) / np.maximum(n, 1), 0.0))


def _early(traj, scene):
    """(t - t_touch, r) over the early spreading 0.05 < V t / R < 0.35 (R the ball radius)."""
    t1, _, _, _ = contact_interval(traj, scene) if _releases(traj, scene) else (_touch(traj, scene), 0, 0, 0)
    b = ref.body(scene)
    tau = traj.t - t1
    keep = (tau * b["v"] / b["R"] > 0.05) & (tau * b["v"] / b["R"] < 0.35)
    if keep.sum() < 3:
        raise Unmeasurable("fewer than 3 samples in the early spreading window 0.05 < V t / R < 0.35")
    return tau[keep], spreading_radius(traj, scene)[keep], b


def _releases(traj, scene):
    try:
        contact_interval(traj, scene)
        return True
    except ValueError:
        return False


def _touch(traj, scene):
    a, pos, sg = _floor(scene)
    gap = np.min(sg * (traj.x[:, :, a] - pos) - traj.fields["radius"][None, :], axis=1)
    k = int(np.nonzero(gap <= 0)[0][0])
    return traj.t[k - 1] + (traj.t[k] - traj.t[k - 1]) * gap[k - 1] / (gap[k - 1] - gap[k])


@observable("spreading_exponent", method=M)
def spreading_exponent(traj, scene) -> float:
    """Slope of log r against log (t - t_touch) over the early spreading (1/2 for r ~ sqrt(t))."""
    tau, r, _ = _early(traj, scene)
    return float(np.polyfit(np.log(tau), np.log(r), 1)[0])


@observable("spreading_prefactor", method=M)
def spreading_prefactor(traj, scene) -> float:
    """Least-squares c in r = c sqrt(R V (t - t_touch)) over the early spreading (Riboux &
    Gordillo 2014: sqrt 3)."""
    tau, r, b = _early(traj, scene)
    s = np.sqrt(b["R"] * b["v"] * tau)
    return float(s @ r / (s @ s))


@observable("spreading_factor", method=M)
def spreading_factor(traj, scene) -> float:
    """Largest spreading radius over the ball radius, r_max / R."""
    return float(spreading_radius(traj, scene).max() / ref.body(scene)["R"])


@observable("horizontal_momentum_error", method=M)
def horizontal_momentum_error(traj, scene) -> float:
    """max_t |P along the floor| / (M v_impact): conserved by pair forces and a frictionless floor."""
    a, _, _ = _floor(scene)
    _, v, Mt = centre(traj)
    other = [b for b in range(3) if b != a]
    return float(np.max(np.linalg.norm(v[:, other], axis=1)) / ref.body(scene)["v"])
