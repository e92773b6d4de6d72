"""One process at a time compiles a disk-cached numba kernel; the others wait and load it.

The report's two workers, pytest-xdist's and an engine's child beside them each start with the
same empty numba cache. Where two of them reach the same kernel at once, both compiled it: a
fresh clone's report compiled run_aa19 twice (18.6 s + 11.5 s), advance_sq twice (8.8 + 9.5 s)
and _binned_pairs twice (4.3 + 4.1 s), ~77 of its 213 s of compilation. Here the dispatcher's
compile (numba.core.dispatcher.Dispatcher.compile, which looks in the disk cache before it
compiles) runs under an exclusive file lock beside the kernel's cache index, one lock per
function and closure contents (numba keys a closure's compiled variants by them, so the SPH
loops built per model combination do not wait for each other). The second process's look into
the cache then finds what the first wrote. Kernels without a disk cache, and signatures already
compiled in this process, take no lock, and so do the kernels of any module outside partival (a
user's own, in a process that imports partival). Installed on import of partival.reference
(before any kernel module imports numba: the patch waits for numba.core.dispatcher's import).
"""
from __future__ import annotations

import hashlib
import importlib.abc
import importlib.util
import os
import sys
import threading

_TARGET = "numba.core.dispatcher"
SCOPE = ("partival.",)  # the modules whose kernels take the lock
_HELD = threading.local()  # lock files this thread holds (a compile nested in a compile)


def _lock_path(disp, sig) -> str | None:
    """The lock file of this function and closure, beside numba's index of its cache; None where
    the function has no disk cache or the signature is compiled in this process already."""
    from numba.core import sigutils
    if not (getattr(disp.py_func, "__module__", None) or "").startswith(SCOPE):
        return None  # a user's own kernels compile as numba compiles them
    index = getattr(getattr(getattr(disp, "_cache", None), "_cache_file", None), "_index_path", None)
    if index is None or not disp._can_compile:
        return None
    args, _ = sigutils.normalize_signature(sig)
    if tuple(args) in disp.overloads:
        return None
    tag = getattr(disp, "_partival_lock_tag", None)
    if tag is None:
        tag = hashlib.sha256(repr(disp._cache._index_key(sig, disp.targetctx.codegen())[2]).encode()).hexdigest()[:16]
        disp._partival_lock_tag = tag
    return f"{index}.{tag}.lock"


def _locked(compile_):
    def compile(self, sig):
        try:
            path = _lock_path(self, sig)
        except Exception:  # numba's internals moved: compile as numba does, unlocked
            path = None
        held = _HELD.__dict__.setdefault("paths", set())
        if path is None or path in held:
            return compile_(self, sig)
        try:
            os.makedirs(os.path.dirname(path), exist_ok=True)
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError:  # a cache folder this process cannot write: numba's own fallback applies
            return compile_(self, sig)
        import fcntl
        held.add(path)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            return compile_(self, sig)
        finally:
            held.discard(path)
            os.close(fd)  # releases the lock
    compile.__wrapped__ = compile_
    return compile


def patch(module) -> None:
    d = module.Dispatcher
    if not getattr(d.compile, "_partival_locked", False):
        d.compile = _locked(d.compile)
        d.compile._partival_locked = True


class _AfterImport(importlib.abc.MetaPathFinder):
    """Patches numba.core.dispatcher as soon as numba has executed it."""

    def find_spec(self, name, path, target=None):
        if name != _TARGET:
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        run = spec.loader.exec_module

        def exec_module(module):
            run(module)
            patch(module)
        spec.loader.exec_module = exec_module
        return spec


def install() -> None:
    if _TARGET in sys.modules:
        patch(sys.modules[_TARGET])
    elif not any(isinstance(f, _AfterImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterImport())
