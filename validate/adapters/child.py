"""Run an engine in a child process: a segfault or a hang there is one case's error."""
from __future__ import annotations

import multiprocessing as mp
import os
import traceback
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool


class EngineError(RuntimeError):
    """The external engine failed; the message says why (its own error, or how the child died)."""


def _call(fn, args):
    try:
        return ("ok", fn(*args))
    except BaseException as e:  # report everything the engine raised, with its type
        return ("error", f"{type(e).__name__}: {e}", traceback.format_exc(limit=3))


# A hung engine must not stall every case after it: the default wall-clock limit of one child,
# in seconds (PARTIVAL_ENGINE_TIMEOUT overrides it; a call may pass its own).
DEFAULT_TIMEOUT = float(os.environ.get("PARTIVAL_ENGINE_TIMEOUT", "1800"))


# keep=True: one long-lived child per process (per report worker), replaced after any failure
# or this many calls. Loading LAMMPS's library in a fresh spawned child took 1.8-2.1 s a
# run against 0.2-0.8 s for the bare spawn (measured, 2 vCPUs): about 2 s of every LAMMPS run.
KEEP_CALLS = 200
_KEPT = {"pool": None, "calls": 0, "pid": None}


def _pool(keep: bool):
    if not keep:
        return ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn"))
    if _KEPT["pool"] is None or _KEPT["pid"] != os.getpid() or _KEPT["calls"] >= KEEP_CALLS:
        _discard()
        _KEPT.update(pool=ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn")),
                     calls=0, pid=os.getpid())
    _KEPT["calls"] += 1
    return _KEPT["pool"]


def _discard(kill: bool = False):
    """Shut the long-lived child down (kill: at once, e.g. after a timeout)."""
    pool = _KEPT["pool"] if _KEPT["pid"] == os.getpid() else None
    _KEPT.update(pool=None, calls=0, pid=None)
    if pool is not None:
        if kill:
            for p in list((pool._processes or {}).values()):
                p.kill()
        pool.shutdown(wait=not kill, cancel_futures=True)


def run_isolated(fn, *args, timeout: float | None = None, keep: bool = False):
    """fn(*args) in a spawned child process; returns its value or raises EngineError.

    fn and args must be picklable (a module-level function and plain data). timeout: seconds
    (default DEFAULT_TIMEOUT); the child is killed when it runs longer. keep: run in this
    process's long-lived child (the LAMMPS runs: the library is loaded once, not once a run)
    instead of a fresh one; fn must then leave no state behind (each LAMMPS run opens and
    closes its own instance). Only a run that succeeded leaves the child for the next: an
    error, a crash, an abort or a timeout ends it and the next call starts a new one, so one
    failing run is still that run's error only and cannot poison the runs after it.
    """
    timeout = DEFAULT_TIMEOUT if timeout is None else timeout
    pool = _pool(keep)
    try:
        future = pool.submit(_call, fn, args)
        try:
            out = future.result(timeout=timeout)
        except BrokenProcessPool:
            if keep:
                _discard()
            raise EngineError("the engine's process died (crash or abort)") from None
        except TimeoutError:
            if keep:
                _discard(kill=True)
            else:
                for p in list(pool._processes.values()):
                    p.kill()
            raise EngineError(f"the engine did not finish within {timeout:g} s (killed)") from None
    finally:
        if not keep:
            pool.shutdown(wait=True)
    if out[0] == "error":
        if keep:  # an engine's failure may poison its process (docs/lammps.md): not reused
            _discard()
        raise EngineError(out[1])
    return out[1]
