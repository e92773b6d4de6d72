"""Numba kernels compiled on first use, so that importing a method imports no compiler.

`@lazy_njit(**options)` marks a module-level function; the first call of any marked function of
a module (or `ready(namespace)`) imports numba and replaces EVERY marked function in that
module's namespace by its numba dispatcher, after resolving the marked functions it imported
from other modules by name: the kernels call each other by their global names, and numba must
find dispatchers there when it compiles them. Numba's disk cache works as under @numba.njit (the
same functions, source files and options). A compiled closure defined inside a function calls
`ready(globals())` first. Why: every `partival` command loads every method, and six of their
modules imported numba at load, about 0.3 s of each command (0.45 s in all), also of one that
refuses a scene or only reads the results store. HAVE_NUMBA: numba is installed (found, not
imported)."""
from __future__ import annotations

import importlib.util
import sys
import threading

HAVE_NUMBA = importlib.util.find_spec("numba") is not None
_LOCK = threading.RLock()
_GROUPS: dict = {}


class _Group:
    """The marked functions of one module and the module's namespace."""

    def __init__(self, namespace: dict):
        self.namespace, self.marked, self.done = namespace, [], False

    def compile(self) -> None:
        if self.done:
            return
        with _LOCK:
            if self.done:
                return
            import numba

            for name, value in list(self.namespace.items()):  # kernels imported from other modules
                if isinstance(value, LazyKernel) and value.group is not self:
                    value.group.compile()
                    self.namespace[name] = value.group.namespace[value.name]
            for name, fn, options in self.marked:
                self.namespace[name] = numba.njit(**options)(fn)
            self.done = True


class LazyKernel:
    """Stands in the module's namespace until its group compiles; a caller that imported it
    by name keeps calling through it (one more Python call)."""

    def __init__(self, group: _Group, name: str, fn):
        self.group, self.name, self.py_func = group, name, fn
        self.__doc__, self.__name__, self.__wrapped__ = fn.__doc__, name, fn

    def __call__(self, *args):
        self.group.compile()
        return self.group.namespace[self.name](*args)


def _group(namespace: dict) -> _Group:
    return _GROUPS.setdefault(namespace["__name__"], _Group(namespace))


def lazy_njit(**options):
    """numba.njit(**options), compiled with the rest of its module on the first call."""
    group = _group(sys._getframe(1).f_globals)

    def mark(fn):
        group.marked.append((fn.__name__, fn, options))
        return LazyKernel(group, fn.__name__, fn)
    return mark


def ready(namespace: dict) -> None:
    """Compile the marked functions of the module whose globals are `namespace` now (before a
    compiled closure that calls them is defined)."""
    _group(namespace).compile()
