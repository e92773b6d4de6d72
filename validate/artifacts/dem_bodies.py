"""Artifacts of the DEM body cases (Problem 9.2): a VTU/PVD series of the run for ParaView, a
picture sequence (pyvista off-screen, in a child process), the energy budget against time, the
saved LAMMPS input, a law's own figure (a drop's spreading, a spinning clump's angular momentum),
and on drop_rigid's page the four laws side by side: pictures, energy budgets, restitution and
the cost of each law and effect per step (reports/.../four_laws.csv)."""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from . import left_out
from ..results import atomic_write

LAWS = ("drop_rigid", "drop_elastic", "drop_viscous", "drop_fluid")
PARTS = {"kinetic": "kinetic", "gravity": "gravitational", "contact": "contact", "bond": "bond",
         "pair": "pair (cohesion)", "dissipated": "dissipated"}


def body_artifacts(scene, traj, out: Path, quick: bool = False) -> list:
    """[(title, path)] for one body case, from its reference trajectory."""
    out.mkdir(parents=True, exist_ok=True)
    pvd = write_series(traj, out / "series")
    items = [("VTU/PVD series of the run (radius, velocity; open series.pvd in ParaView)", pvd)]
    frames = _frames(traj, 4)
    png = out / "sequence.png"
    items.append(("Picture sequence" + _render(traj, frames, png, [f"t = {traj.t[k] * 1e3:.2f} ms" for k in frames]),
                  png))
    items.append(("Energy budget against time", budget_figure(traj, scene, out / "energy_budget.png")))
    items.append(lammps_input(scene, out))
    if "cohesion" in scene.effects:
        items.append(("Wetted radius against time, with sqrt(2 R V t) and sqrt(3 R V t)",
                      spreading_figure(traj, scene, out / "spreading.png")))
    if scene.id == "dem.drop_rigid":
        items += four_laws(quick, out)
    return items


def write_series(traj, folder: Path, frames: int = 40) -> Path:
    """VTU files of every k-th sample (spheres as vertices with radius and velocity) and the
    PVD index that orders them in time; written atomically. Returns the PVD path."""
    import meshio
    folder.mkdir(parents=True, exist_ok=True)
    keep = np.unique(np.linspace(0, len(traj.t) - 1, min(frames, len(traj.t))).astype(int))
    rows = []
    for n, k in enumerate(keep):
        name = f"frame_{n:04d}.vtu"
        mesh = meshio.Mesh(traj.x[k], [("vertex", np.arange(traj.x.shape[1])[:, None])],
                           point_data={"radius": traj.fields["radius"], "velocity": traj.v[k]})
        tmp = folder / ("." + name)
        meshio.write(tmp, mesh)
        tmp.replace(folder / name)
        rows.append(f'    <DataSet timestep="{traj.t[k]!r}" part="0" file="{folder.name}/{name}"/>')
    pvd = folder.parent / f"{folder.name}.pvd"
    atomic_write(pvd, '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
                 + "\n".join(rows) + "\n  </Collection>\n</VTKFile>\n")
    return pvd


def _frames(traj, n):
    """n samples spread over the run, the deepest approach among them."""
    z = (traj.fields["mass"][None, :] * traj.x[:, :, 2]).sum(1)
    picks = set(np.linspace(0, len(traj.t) - 1, n - 1).astype(int)) | {int(np.argmin(z))}
    return sorted(picks)


def _render(traj, frames, png, titles) -> str:
    """Render the frames side by side with pyvista off-screen in a child process (VTK can abort
    without a display); a matplotlib picture when it cannot. Returns a caption suffix."""
    from ..adapters.child import run_isolated
    stack = [(traj.x[k], traj.fields["radius"], np.linalg.norm(traj.v[k], axis=1)) for k in frames]
    try:
        run_isolated(render_strip, stack, str(png), titles, timeout=180, keep="render")
        return " (pyvista, off-screen; colour: speed)"
    except Exception as e:  # no OpenGL context here
        _scatter_strip(stack, png, titles)
        return f" (matplotlib: pyvista could not render here, {type(e).__name__})"


def render_strip(stack, png: str, titles) -> str:
    """Spheres of each (x (N, 3), radius (N,), speed (N,)) as glyphs, one view per frame."""
    import pyvista as pv
    pv.OFF_SCREEN = True
    p = pv.Plotter(off_screen=True, shape=(1, len(stack)), window_size=(320 * len(stack), 240), border=False)
    lo = np.min([x.min(0) for x, _, _ in stack], axis=0)
    hi = np.max([x.max(0) for x, _, _ in stack], axis=0)
    for c, ((x, r, speed), title) in enumerate(zip(stack, titles)):
        p.subplot(0, c)
        cloud = pv.PolyData(x)
        cloud["radius"], cloud["speed"] = r, speed
        glyphs = cloud.glyph(scale="radius", factor=2.0, geom=pv.Sphere(theta_resolution=10, phi_resolution=10),
                             orient=False)
        p.add_mesh(glyphs, scalars="speed", cmap="viridis", clim=[0, max(float(np.max(stack[0][2])), 1e-12)],
                   show_scalar_bar=False, smooth_shading=True)
        floor = pv.Plane(center=(0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.0), direction=(0, 0, 1),
                         i_size=2.5 * (hi[0] - lo[0]) + 1e-3, j_size=2.5 * (hi[1] - lo[1]) + 1e-3)
        p.add_mesh(floor, color="lightgrey")
        p.add_text(title, font_size=9)
        span = max(hi[0] - lo[0], hi[2])
        p.camera_position = [(0.5 * (lo[0] + hi[0]), lo[1] - 2.6 * span, 0.9 * hi[2]),
                             (0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.45 * hi[2]), (0, 0, 1)]
    tmp = str(Path(png).with_name("." + Path(png).name))
    p.screenshot(tmp)
    p.close()
    Path(tmp).replace(png)
    return png


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    _plt().close(fig)
    atomic_write(path, buf.getvalue())
    return path


def _scatter_strip(stack, png, titles):
    plt = _plt()
    fig, axes = plt.subplots(1, len(stack), figsize=(3 * len(stack), 3), sharex=True, sharey=True)
    for ax, (x, r, s), title in zip(np.atleast_1d(axes), stack, titles):
        ax.scatter(x[:, 0] * 1e3, x[:, 2] * 1e3, s=3, c=s)
        ax.set_title(title, fontsize=8)
        ax.set_aspect("equal")
    _save(fig, png)


def budget_figure(traj, scene, path, ax=None):
    """Each part of the energy budget against time (relative to its value at t = 0), mJ."""
    plt = _plt()
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
    total = 0.0
    for k, label in PARTS.items():
        e = traj.fields.get(f"energy_{k}")
        if e is None:
            continue
        d = e - e[0]
        total = total + d
        ax.plot(traj.t * 1e3, d * 1e3, label=label)
    ax.plot(traj.t * 1e3, total * 1e3, "k--", lw=0.8, label="sum (budget error)")
    ax.set_xlabel("t, ms")
    ax.set_ylabel("change since t = 0, mJ")
    ax.legend(fontsize=7)
    if own:
        ax.set_title(scene.title, fontsize=8)
        fig.tight_layout()
        return _save(fig, path)


def spreading_figure(traj, scene, path):
    from ..observables.dem_bodies import _touch, spreading_radius
    from ..analytic.dem_bodies import body
    plt = _plt()
    b, t1 = body(scene), _touch(traj, scene)
    tau = np.maximum(traj.t - t1, 0.0) * b["v"] / b["R"]
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.plot(tau, spreading_radius(traj, scene) / b["R"], ".-", ms=3, label="DEM drop (reference)")
    for c, name in ((np.sqrt(2), "sqrt(2 R V t): the sphere truncated"), (np.sqrt(3), "sqrt(3 R V t): Riboux & Gordillo 2014")):
        ax.plot(tau, c * np.sqrt(tau), "--", label=name)
    ax.set_xlim(0, min(1.5, tau.max()))
    ax.set_ylim(0, 2.0)
    ax.set_xlabel("V t / R (t from the touch)")
    ax.set_ylabel("wetted radius / R")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def lammps_input(scene, out: Path):
    """(title, path) of the LAMMPS input this scene translates to (written, not run); where
    there is none, a note file saying why (LAMMPS n/a on the scene, or the error writing it)."""
    from ..adapters import get
    try:
        why = get("lammps").supports(scene)
        if not why:
            from ..adapters.lammps_dem import write_input
            return ("LAMMPS input (rerun with lmp -in <file> in its folder; the data file beside it)",
                    write_input(scene)[0])
    except Exception as e:  # noqa: BLE001 - the input is an aside of the page: its failure is noted
        why = e
    text = left_out(None, scene, "the LAMMPS input", why)
    note = out / "lammps_input.txt"
    atomic_write(note, f"No LAMMPS input for {scene.id}: {text}\n")
    return f"LAMMPS input: none ({text})", note


def four_laws(quick: bool, out: Path) -> list:
    """The four Problem 9.2 scenes side by side: a picture at the deepest approach and at the
    end, the energy budget, restitution, and the cost per step of each law and its groups."""
    from .. import cases
    from ..observables.dem_bodies import body_restitution
    from ..runner import trajectory
    plt = _plt()
    fig, axes = plt.subplots(2, 4, figsize=(16, 6.6))
    rows = []
    for c, cid in enumerate(LAWS):
        s = cases.load(f"dem.{cid}", quick=quick)
        tr = trajectory(s)
        k = _frames(tr, 2)
        ax = axes[0, c]
        for kk, alpha in ((k[len(k) // 2], 1.0), (len(tr.t) - 1, 0.35)):
            ax.scatter(tr.x[kk, :, 0] * 1e3, tr.x[kk, :, 2] * 1e3, s=2, alpha=alpha)
        ax.axhline(0, color="0.5")
        ax.set_aspect("equal")
        if "cohesion" in s.effects:  # a drop that spreads has no rebound: its centre's speed at t_end
            vz = (tr.fields["mass"] * tr.v[-1, :, 2]).sum() / tr.fields["mass"].sum()
            e = float(vz / s.geometry["drop_speed"])
        else:
            e = body_restitution(tr, s)
        steps = tr.meta["steps"]
        row = dict(law=cid.split("_")[1], particles=tr.meta["particles"], restitution=e,
                   us_per_step=1e6 * tr.meta["run_s"] / steps,
                   **{f"{g}_us": 1e6 * v / steps for g, v in tr.meta["cost_s"].items()},
                   dissipated_fraction=float(tr.fields["energy_dissipated"][-1] / tr.fields["energy_kinetic"].max()))
        rows.append(row)
        what = "v_cm(t_end) / V" if "cohesion" in s.effects else "e"
        ax.set_title(f"{row['law']}: {what} = {e:.3f}, {row['us_per_step']:.0f} us/step", fontsize=9)
        budget_figure(tr, s, None, ax=axes[1, c])
    fig.tight_layout()
    items = [("The four laws side by side (side view at the deepest approach, faded at the end; energy budgets; "
              "restitution and cost per step, reference engine)", _save(fig, out / "four_laws.png"))]
    import pandas as pd
    csv = out / "four_laws.csv"
    atomic_write(csv, pd.DataFrame(rows).to_csv(index=False))
    items.append(("The four laws: particles, restitution, microseconds per step in all and per group of terms "
                  "(contact, bonds, pair law, neighbour search, gravity, rigid clump), dissipated fraction", csv))
    return items
