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
    from pathlib import Path
    return [p.stem[len("lammps_"):] for p in Path(__file__).parent.glob("lammps_*.py")
            if p.stem != "lammps_core"]


def _version():
    from ..cache import dist_version
    return f"lammps {dist_version('lammps')}"


ADAPTER = register(Adapter("lammps", _supports, _run, "LAMMPS (PyPI wheel) in a child process",
                           methods=_methods, version=_version,
                           code=lambda s: ["validate.adapters.lammps", f"validate.adapters.lammps_{s.method}"]))
