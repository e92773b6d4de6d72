"""The LAMMPS engine: one adapter, one translator module per method.

`validate/adapters/lammps_<method>.py` provides `supports(scene) -> None | reason` and
`run(scene) -> Trajectory` (the latter driving LAMMPS through `lammps_core.run_script`,
i.e. in a child process). A method without a translator is n/a with the reason.
"""
from __future__ import annotations

import importlib

from . import Adapter, register
from .lammps_core import available


def _translator(scene):
    try:
        return importlib.import_module(f"validate.adapters.lammps_{scene.method}")
    except ModuleNotFoundError:
        return None


def _supports(scene):
    reason = available()
    if reason:
        return reason
    mod = _translator(scene)
    if mod is None:
        return f"no LAMMPS translation for method {scene.method!r}"
    return mod.supports(scene)


def _run(scene):
    traj = _translator(scene).run(scene)
    traj.meta.setdefault("engine", "lammps")
    return traj


def _methods():
    """The chapter's methods with a translator module (lammps_core and lammps_mpi are helpers)."""
    from pathlib import Path
    from reference import effects as fx
    fx.load_all()
    return [m for m in fx.METHODS if (Path(__file__).parent / f"lammps_{m}.py").exists()]


def _version():
    from ..cache import dist_version
    return f"lammps {dist_version('lammps')}"


ADAPTER = register(Adapter("lammps", _supports, _run, "LAMMPS (PyPI wheel) in a child process",
                           methods=_methods, version=_version,
                           code=lambda s: ["validate.adapters.lammps", f"validate.adapters.lammps_{s.method}"]))
