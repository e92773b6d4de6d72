"""Observables: ONE function per named quantity, shared by every engine.

`OBSERVABLES[name](traj, scene) -> float`. Generic ones live in `generic.py`; a method's own
in `<method>.py`. An error observable compares the trajectory with the case's
`[analytic] solution`.
"""
from ..registry import Registry

OBSERVABLES = Registry("observable", "validate.observables")


def observable(name: str, method: str | None = None):
    """Register an observable; a method-specific one (`method=`) wins over a generic one."""
    return OBSERVABLES.register(f"{method}:{name}" if method else name)


def lookup(name: str, method: str):
    OBSERVABLES.load()
    fn = OBSERVABLES.get(f"{method}:{name}") or OBSERVABLES.get(name)
    if fn is None:
        valid = sorted({k.split(":")[-1] for k in OBSERVABLES if ":" not in k or k.startswith(method + ":")})
        raise KeyError(f"unknown observable {name!r} for method {method!r} (valid: {', '.join(valid)})")
    return fn


def names_for(method: str) -> list[str]:
    OBSERVABLES.load()
    return sorted({k.split(":")[-1] for k in OBSERVABLES if ":" not in k or k.startswith(method + ":")})


def observe(name: str, traj, scene) -> float:
    return float(lookup(name, scene.method)(traj, scene))
