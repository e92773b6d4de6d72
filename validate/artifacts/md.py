"""Pictures for the `md` cases: the NVE energy history at three time steps, the divergence of
the reference from LAMMPS, g(r) of both engines, U/N and P against the NIST table with error
bars; and a VTU file of the final atoms (meshio) for ParaView."""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..analytic import md as ref  # noqa: E402
from ..observables import md as obs  # noqa: E402
from ..report.figures import save_png  # noqa: E402
from . import artifact  # noqa: E402
from ..runner import trajectory  # noqa: E402


def _lammps(scene):
    """The LAMMPS run of the scene (the checks' own when the report keeps it), or None (not
    installed / n/a)."""
    from ..adapters import get
    return trajectory(scene, "lammps") if get("lammps").supports(scene) is None else None


def energy_history(scene, out):
    """E(t)/N - E(0)/N of NVE runs at dt/2, dt and 2 dt (the bounded error scales as dt^2)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    dt = scene.time["dt"]
    last = None
    for k, h in enumerate((2 * dt, dt, dt / 2)):
        s = scene.override({"time.dt": h, "time.sample_every": max(1, int(round(scene.time["sample_every"] * dt / h)))})
        tr = trajectory(s)
        n = tr.x.shape[1]
        ax.plot(tr.t, (tr.energy - tr.energy[0]) / n, f"C{k}-", lw=0.8, label=f"dt = {h:g} tau")
        last = tr
    ax.set_xlabel("t, tau")
    ax.set_ylabel("(E(t) - E(0)) / N, epsilon")
    ax.set_title(f"{scene.title}\n{n} atoms, {scene.effects['pair'].model} at r_c = "
                 f"{scene.effects['pair'].params['cutoff']:g}", fontsize=8)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return [("Energy error of velocity Verlet in NVE at three time steps",
             save_png(fig, out / "energy_history.png")), ("Final atoms (VTU; open in ParaView)", write_vtu(last, out / "final_atoms.vtu"))]


def divergence(scene, out):
    """log10 max_i |x_i - x_i,LAMMPS| against t: round-off, then exponential growth (chaos)."""
    a, b = trajectory(scene), _lammps(scene)
    if b is None:
        return []
    d = obs._deviation(a, b)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.semilogy(a.t, np.maximum(d, 1e-17), "C0-", lw=1)
    lam = obs.lyapunov_exponent(a, b, scene)
    use = (d > 1e-11) & (d < 1e-3)
    c = np.polyfit(a.t[use], np.log(d[use]), 1)
    ax.semilogy(a.t[use], np.exp(np.polyval(c, a.t[use])), "k--", lw=0.8,
                label=f"exp({lam:.2f} t): the largest Lyapunov exponent")
    ax.axhline(obs.DIVERGED, color="0.6", lw=0.8)
    ax.set_xlabel("t, tau")
    ax.set_ylabel("max_i |x_i - x_i,LAMMPS|, sigma")
    ax.set_title("Reference against LAMMPS lj/cut from the same data file", fontsize=9)
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return [("Divergence of the reference from LAMMPS (the same NVE trajectory to round-off, then chaos)",
             save_png(fig, out / "divergence.png"))]


def rdf_both(scene, out):
    """g(r) of the reference (histogram of its positions) and of LAMMPS (compute rdf), and
    the mean squared displacement of both."""
    a, b = trajectory(scene), _lammps(scene)
    fig, (g_ax, m_ax) = plt.subplots(1, 2, figsize=(10, 4))
    runs = [("reference", a)] + ([("LAMMPS (compute rdf)", b)] if b is not None else [])
    for (label, tr), style in zip(runs, ("C0-", "C3--")):
        r, g = obs.engine_rdf(tr, scene)
        g_ax.plot(r, g, style, lw=1, label=label)
        lag, m = obs.msd(tr, scene)
        m_ax.plot(lag, m, style, lw=1, label=f"{label.split(' ')[0]}: D = {obs.diffusion_coefficient(tr, scene):.4f}")
    row = ref.nist_row(scene, "md")
    lag = np.linspace(0, lag[-1], 50)
    m_ax.plot(lag, 6 * row["D"] * lag, "k:", lw=1, label=f"6 D_NIST t, D_NIST = {row['D']:g}")
    g_ax.axhline(1.0, color="0.7", lw=0.8)
    g_ax.set_xlabel("r, sigma")
    g_ax.set_ylabel("g(r)")
    m_ax.set_xlabel("lag, tau")
    m_ax.set_ylabel("MSD, sigma^2")
    for ax in (g_ax, m_ax):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(scene.title, fontsize=9)
    return [("g(r) of both engines and their mean squared displacements", save_png(fig, out / "rdf_msd.png"))]


def nist_eos(scene, out):
    """<U>/N and <P> at each density of the case against the NIST table, with error bars
    (ours: block standard errors; NIST's as printed)."""
    pts = []
    sets = [dict(e["set"]) for e in scene.expect if "geometry.density" in dict(e["set"])] or [{}]
    for st in sets:
        s = scene.override(st)
        rho = s.geometry["density"]
        if any(p[0] == rho for p in pts):
            continue
        tr = trajectory(s)
        w = obs.window(tr, s)
        u = obs.block_mean(tr.fields["potential"][w] / tr.x.shape[1])
        p = obs.block_mean(tr.fields["pressure"][w])
        row = ref.nist_row(s, "mc")
        pts.append((rho, u, p, row))
    pts.sort()
    rho = np.array([q[0] for q in pts])
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, k, name, key in ((axes[0], 1, "U/N, epsilon", "U"), (axes[1], 2, "P, epsilon/sigma^3", "P")):
        ours = np.array([q[k] for q in pts])
        nist = np.array([(q[3][key], q[3][key + "_err"]) for q in pts])
        ax.errorbar(rho, nist[:, 0], yerr=nist[:, 1], fmt="ks", ms=5, capsize=3, label="NIST SRSW NVT MC (mc.htm)")
        ax.errorbar(rho + 0.002, ours[:, 0], yerr=ours[:, 1], fmt="C0o", ms=4, capsize=3,
                    label="reference MD, Langevin NVT (block errors)")
        ax.set_xlabel("rho*")
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"T* = 0.85, N = {tr.x.shape[1]}, r_c = 3 sigma + tail; production "
                 f"{scene.time['t_end'] - scene.time['average_from']:g} tau", fontsize=9)
    table = out / "nist_comparison.json"
    rows = [dict(rho=q[0], U=q[1][0], U_err=q[1][1], U_nist=q[3]["U"], U_nist_err=q[3]["U_err"],
                 P=q[2][0], P_err=q[2][1], P_nist=q[3]["P"], P_nist_err=q[3]["P_err"]) for q in pts]
    from ..results import atomic_write
    atomic_write(table, json.dumps(rows, indent=1))
    return [("U/N and P against the NIST tables, with error bars", save_png(fig, out / "nist_eos.png")),
            ("The numbers of the figure (JSON)", table)]


def write_vtu(traj, path):
    """The final atoms as VTK vertices with their velocity (sigma / tau), positions folded
    into the box."""
    import meshio
    L = traj.fields["box"]
    x = np.mod(traj.x[-1], L)
    mesh = meshio.Mesh(x, [("vertex", np.arange(len(x))[:, None])], point_data={"velocity": traj.v[-1]})
    tmp = Path(path).with_name("." + Path(path).name)
    meshio.write(tmp, mesh, file_format="vtu")
    tmp.replace(path)
    return path


BY_CASE = {"md.nve_energy": energy_history, "md.lammps_trajectory": divergence,
           "md.rdf_diffusion": rdf_both, "md.nist_thermo": nist_eos, "md.nist_dense": nist_eos}


@artifact("md")
def md_artifacts(scene, out: Path, quick: bool = False):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fn = BY_CASE.get(scene.id)
    return fn(scene, out) if fn else []
