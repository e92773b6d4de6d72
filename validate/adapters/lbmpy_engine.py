"""The lbmpy peer (Bauer et al. 2021, Comput. Math. Appl. 81:208; PyPI `lbmpy`): the same D2Q9,
D3Q19 or D3Q27 scene (geometry.lattice -> lbmpy's Stencil of that name), generated and compiled to C by pystencils with the machine's gcc, run in a spawned child
(partival.validate.adapters.child.run_isolated) so that a compiler or kernel failure is one case's error.

Mapping: BGK -> Method.SRT (w = 1/tau); TRT -> Method.TRT with relaxation_rates [w+, w-];
D3Q19 with continuous_equilibrium=False: lbmpy's default equilibrium there is built from the
continuous Maxwellian's moments, which D3Q19 cannot all represent, and differs from the
polynomial w_a rho (1 + 3 c.u + 9/2 (c.u)^2 - 3/2 u.u) by 1.8e-3 of a shear wave's velocity
(measured); the discrete (Hermite) equilibrium is ours.
Guo forcing -> ForceModel.GUO; compressible second-order equilibrium (as partival.reference.lbm);
time_step_order 'collide_stream' so the stored populations are pre-collision, as ours;
half-way walls: NoSlip, moving walls: UBB (density from the wall node's populations, as ours)
on the ghost layers N/S (channel), also T/B (duct, 3D) and also W/E (cavity); periodic otherwise. Initial state:
the equilibrium of the same rho, u. Corners of the cavity may differ (lbmpy's own choice of
wall at a corner); the channel and periodic cases are the same algorithm.

The runs go to one kept child per worker (child.run_isolated keep="lbmpy"), which keeps the
generated steps by everything they are specialised to (grid, rates, force, walls) and sets the
initial populations again for the next run of the same kind: lbmpy's import, the code generation
and the C compiler then run once per kind of step, not once per run (they took 2-2.5 s of every
run). `prepare(scene)` builds the step before a work-precision point's timed runs, so that no
timed run generates code (partival.validate.workprecision).

pystencils keeps each compiled module in its user cache (~/.cache/pystencils/cpujit) under a hash
of the C code and of the compiler's command line, whose -I flags name the headers of pystencils
and numpy inside this checkout's .venv: every new checkout missed the cache and ran gcc again on
every kernel (84 modules, ~110 s of one core, in a fresh clone's report). `stable_includes` points
those flags at a copy of the same headers kept per package version under ~/.cache/partival, and
has the wrapper list the fields in name order (pystencils wrote them in the order of a set whose
hashes follow memory addresses, so each process wrote other C for the same kernel), so a kernel
compiled once on a machine is found again from any checkout and process (docs/scale.md).
"""
from __future__ import annotations

import time

import numpy as np

from partival.reference import lbm
from partival.reference.trajectory import Diverged, Trajectory
from ..cache import dist_version
from . import Adapter, effects_outside, register
from .child import run_isolated


def _supports(scene):
    if scene.method != "lbm":
        return f"lbmpy runs lattice Boltzmann scenes only, not {scene.method!r}"
    try:
        import importlib.util
        if importlib.util.find_spec("lbmpy") is None:
            return "lbmpy is not installed (pip install lbmpy)"
    except ImportError as e:
        return f"lbmpy cannot be imported: {e}"
    return effects_outside(scene, "the lbmpy translation", {
        "collision": {"bgk", "trt"}, "force": {"guo"}, "walls": {"bounce_back"}})


def spec_of(scene) -> dict:
    """Plain data describing the scene for the child process."""
    lat = lbm.Lattice(scene)
    rho, u, U = lbm.initial_fields(scene, lat)
    tm = scene.time
    total = lbm.n_steps(scene, lat)
    return dict(nx=lat.nx, ny=lat.ny, shape=tuple(lat.shape), lattice=lat.st.name, walls_z=lat.walls_z,
                model=scene.effects["collision"].model,
                omega_plus=lat.omega_plus, omega_minus=lat.omega_minus,
                force=[float(v) for v in lat.force], walls=lat.walls, walls_x=lat.walls_x,
                u_top=lat.u_top, u_bottom=lat.u_bottom, rho=rho, u=u, steps=total,
                sample_every=tm["sample_every"] or total, check_every=tm["check_every"],
                steady_tol=tm["steady_tol"], max_speed=tm["max_speed"], nu=lat.nu, U=U)


def kernel_config(threads: int = 1, avx512: bool = False):
    """pystencils 2.0 code-generation options: OpenMP threads and AVX-512 intrinsics (and the
    compiler's stable include flags, stable_includes)."""
    import pystencils as ps
    stable_includes()
    cfg = ps.CreateKernelConfig(target=ps.Target.X86_AVX512 if avx512 else ps.Target.CPU)
    if threads > 1:
        cfg.cpu.openmp.enable = True
        cfg.cpu.openmp.num_threads = int(threads)
    if avx512:
        cfg.cpu.vectorize.enable = True
    return cfg


_INCLUDES: dict = {}  # a package's include folder -> its copy under the user cache (this process)


def _stable_dir(path: str) -> str:
    """The copy of the include folder `path` (inside an installed package) kept under the user
    cache, named by the package and its version (same version, same headers); `path` itself
    where it is not inside site-packages or the copy cannot be made."""
    import os
    import shutil
    import tempfile
    from importlib import metadata
    from pathlib import Path
    if path in _INCLUDES:
        return _INCLUDES[path]
    out = path
    parts = Path(path).parts
    if "site-packages" in parts:
        i = parts.index("site-packages")
        package = parts[i + 1]
        try:
            version = metadata.version(package)
            root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "partival" / "include"
            dest = root / f"{package}-{version}" / Path(*parts[i + 2:])
            if not dest.is_dir():
                dest.parent.mkdir(parents=True, exist_ok=True)
                tmp = Path(tempfile.mkdtemp(dir=dest.parent, prefix=".tmp-"))
                shutil.copytree(path, tmp / "d")
                try:
                    os.replace(tmp / "d", dest)  # atomic: another process may have made it meanwhile
                except OSError:
                    pass
                shutil.rmtree(tmp, ignore_errors=True)
            out = str(dest) if dest.is_dir() else path
        except (OSError, metadata.PackageNotFoundError):
            out = path
    _INCLUDES[path] = out
    return out


class _SortedFields:
    """A kernel seen through: its fields in name order (pystencils iterates a set of them)."""

    def __init__(self, kernel):
        self._kernel = kernel

    def __getattr__(self, name):
        return getattr(self._kernel, name)

    def get_fields(self):
        return sorted(self._kernel.get_fields(), key=lambda f: (f.name, str(f)))


def _sorted_params(handle):
    """pystencils' wrapper writer `handle` (DefaultExtensionModuleBuilder._handle_params) on the
    kernel's fields in name order: it wrote the fields' shape checks in the order of a set of
    Field objects, whose hashes include their data type's (an object hash: a memory address), so
    the same kernel came out as other C from process to process and missed the module cache.
    Only the order of independent checks changes; the kernel is the same."""
    def wrapped(self, kernel):
        return handle(self, _SortedFields(kernel))
    wrapped.partival_stable = True
    return wrapped


def stable_includes() -> None:
    """Make pystencils' -I flags name the version-keyed copies of its and numpy's headers
    (_stable_dir) and its wrapper code list the fields in name order (_sorted_params) in this
    process, so that its compiled-module cache answers across checkouts and processes.
    Idempotent; the compiled code is the same (the same headers, the same checks)."""
    from pystencils.jit.cpu import default_module_builder as dmb
    builder = getattr(dmb, "DefaultExtensionModuleBuilder", None)
    handle = getattr(builder, "_handle_params", None)
    if handle is not None and not getattr(handle, "partival_stable", False):
        builder._handle_params = _sorted_params(handle)
    from pystencils.jit.cpu.compiler_info import CompilerInfo
    todo, classes = [CompilerInfo], []
    while todo:  # every compiler class that spells its own include flags (gcc and clang share one)
        cls = todo.pop()
        todo += cls.__subclasses__()
        if "include_flags" in vars(cls) and not getattr(cls.include_flags, "__isabstractmethod__", False):
            classes.append(cls)
    for cls in classes:
        flags = cls.include_flags
        if not getattr(flags, "partival_stable", False):
            def stable(self, include_dirs, _flags=flags):
                return _flags(self, [_stable_dir(d) for d in include_dirs])
            stable.partival_stable = True
            cls.include_flags = stable


def build_step(spec, config=None):
    """A lbmpy LatticeBoltzmannStep for `spec` (call inside the child)."""
    stable_includes()
    from lbmpy import ForceModel, LBMConfig, LBStencil, Method, Stencil
    from lbmpy.boundaries import UBB, NoSlip
    from lbmpy.lbstep import LatticeBoltzmannStep
    from pystencils.slicing import slice_from_direction

    shape = tuple(spec.get("shape", (spec["nx"], spec["ny"])))
    d = len(shape)
    kw = dict(stencil=LBStencil(getattr(Stencil, spec.get("lattice", "D2Q9"))), compressible=True)
    if spec.get("lattice") == "D3Q19":  # D3Q19 cannot hold the Maxwellian's third moments: lbmpy's
        kw.update(continuous_equilibrium=False)  # default then differs from w (1 + 3 c.u + ...)
    if spec["model"] == "bgk":
        kw.update(method=Method.SRT, relaxation_rate=spec["omega_plus"])
    else:
        kw.update(method=Method.TRT, relaxation_rates=[spec["omega_plus"], spec["omega_minus"]])
    if any(spec["force"]):
        kw.update(force=tuple(spec["force"]), force_model=ForceModel.GUO)
    walls_z = spec.get("walls_z", False)
    periodicity = (not spec["walls_x"], not spec["walls"], not walls_z)[:d]
    step = LatticeBoltzmannStep(domain_size=shape, periodicity=periodicity,
                                lbm_config=LBMConfig(**kw), config=config,
                                time_step_order="collide_stream", name="partival")
    if spec["walls"]:
        bh = step.boundary_handling
        if spec["walls_x"]:
            bh.set_boundary(NoSlip(), slice_from_direction("W", d))
            bh.set_boundary(NoSlip(), slice_from_direction("E", d))
        if walls_z:
            bh.set_boundary(NoSlip(), slice_from_direction("B", d))
            bh.set_boundary(NoSlip(), slice_from_direction("T", d))
        for side, uw in (("S", spec["u_bottom"]), ("N", spec["u_top"])):
            bh.set_boundary(UBB((uw,) + (0.0,) * (d - 1)) if uw else NoSlip(), slice_from_direction(side, d))
    _initialise(step, spec)
    return step


def _initialise(step, spec):
    """The populations at the equilibrium of the spec's rho, u (again, on a kept step)."""
    dh = step.data_handling
    for b in dh.iterate(ghost_layers=False):
        np.copyto(b[step.velocity_data_name], np.moveaxis(spec["u"], 0, -1)[b.global_slice])
        np.copyto(b[step.density_data_name], spec["rho"][b.global_slice])
    step.set_pdf_fields_from_macroscopic_values()


_STEPS: dict = {}  # in the kept child: the built steps by what their code is specialised to


def _kind(spec) -> tuple:
    return (tuple(spec.get("shape", ())), spec.get("lattice"), spec.get("walls_z"), spec["nx"], spec["ny"], spec["model"], spec["omega_plus"], spec["omega_minus"],
            tuple(spec["force"]), spec["walls"], spec["walls_x"], spec["u_top"], spec["u_bottom"])


def kept_step(spec):
    """The kept step of the spec's kind with its initial populations set, or a new one
    (call inside the child)."""
    step = _STEPS.get(_kind(spec))
    if step is None:
        if len(_STEPS) >= 16:
            _STEPS.clear()
        step = _STEPS[_kind(spec)] = build_step(spec)
    else:
        _initialise(step, spec)
    return step


def _prepare_in_child(spec) -> None:
    kept_step(spec)


def _fields(step):
    rho = np.array(step.density[(slice(None),) * step.dim], dtype=float)
    return rho, np.moveaxis(np.array(step.velocity[(slice(None),) * (step.dim + 1)]), -1, 0)


def run_in_child(spec) -> dict:
    """The whole run inside the child: samples, steady/divergence checks as partival.reference.lbm."""
    t0 = time.perf_counter()
    step = kept_step(spec)
    setup = time.perf_counter() - t0
    total, every, check = spec["steps"], spec["sample_every"], spec["check_every"]
    chunk = int(np.gcd(every, check)) if every != total else check
    rho, u = _fields(step)
    ts, rhos, us, done, steady, u_check, diverged = [0], [rho], [u], 0, False, u, None
    t1 = time.perf_counter()
    while done < total and not steady:
        n = min(chunk, total - done)
        step.run(n)
        done += n
        if done % check == 0 or done == total:
            rho, u = _fields(step)
            speed = float(np.sqrt((u ** 2).sum(0)).max())
            if not (np.isfinite(speed) and np.isfinite(rho).all()) or speed > spec["max_speed"]:
                diverged = (done, speed)
                break
            if spec["steady_tol"] > 0:
                change = np.abs(u - u_check).max() / check
                steady = bool(change < spec["steady_tol"] * max(np.abs(u).max(), 1e-300))
                u_check = u
        if done % every == 0 or done == total or steady:
            rho, u = _fields(step)
            ts.append(done), rhos.append(rho), us.append(u)
    return dict(t=np.asarray(ts, float), rho=np.stack(rhos), u=np.stack(us), steps=done, steady=steady,
                setup_s=setup, run_s=time.perf_counter() - t1, diverged=diverged)


def run_many(specs) -> list:
    """Several runs in one child process (one lbmpy import): for the cross-engine tests."""
    return [run_in_child(s) for s in specs]


def _prepare(scene):
    """Generate and compile the scene's step in the kept child, untimed."""
    run_isolated(_prepare_in_child, spec_of(scene), timeout=600, keep="lbmpy")


def _run(scene):
    spec = spec_of(scene)
    out = run_isolated(run_in_child, spec, timeout=600, keep="lbmpy")
    if out["diverged"]:
        step, speed = out["diverged"]
        raise Diverged(step, float(step), f"lbmpy: max |u| = {speed:.3g} > {spec['max_speed']:g} "
                       "(or not finite)")
    return Trajectory(out["t"], fields=dict(rho=out["rho"], u=out["u"]),
                      meta=dict(engine="lbmpy", steps=out["steps"], dt=1.0, setup_s=out["setup_s"],
                                run_s=out["run_s"], nu=spec["nu"], U=spec["U"], nx=spec["nx"],
                                ny=spec["ny"], force=spec["force"], steady=out["steady"],
                                mlups=float(np.prod(spec["shape"])) * out["steps"] / max(out["run_s"], 1e-12) / 1e6,
                                **({"nz": spec["shape"][2], "lattice": spec["lattice"]} if len(spec["shape"]) == 3 else {}),
                                notes=["lbmpy: SRT/TRT, Guo force, NoSlip/UBB, collide_stream, "
                                       "compiled C in a kept child process"]))


ADAPTER = register(Adapter("lbmpy", _supports, _run, "lbmpy (pystencils-generated C), in a child process",
                           methods=("lbm",), version=lambda: f"lbmpy {dist_version('lbmpy')}",
                           prepare=_prepare))
