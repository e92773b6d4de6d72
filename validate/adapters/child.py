"""Run an engine in a child process: a segfault or a hang there is one case's error."""
from __future__ import annotations

import multiprocessing as mp
import multiprocessing.util
import os
import sys
import traceback
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from ..interrupt import deferred, kill_tree, worker


class EngineError(RuntimeError):
    """The external engine failed; the message says why (its own error, or how the child died)."""


def _call(fn, args):
    # the child's stdout is the parent's: an engine that prints (lifelib's "Compiling...") would
    # break `--json`; its output goes to stderr (results travel back on the pipe)
    sys.stdout.flush()
    os.dup2(2, 1)
    try:
        return ("ok", fn(*args))
    except BaseException as e:  # report everything the engine raised, with its type
        return ("error", f"{type(e).__name__}: {e}", traceback.format_exc(limit=3))


# A hung engine must not stall every case after it: the default wall-clock limit of one child,
# in seconds (PARTIVAL_ENGINE_TIMEOUT overrides it; a call may pass its own).
DEFAULT_TIMEOUT = float(os.environ.get("PARTIVAL_ENGINE_TIMEOUT", "1800"))


# keep="<name>" (or True: "engine"): one long-lived child per name and process (per report
# worker), replaced after any failure or this many calls. Loading LAMMPS's library in a fresh
# spawned child took 1.8-2.1 s a run against 0.2-0.8 s for the bare spawn (measured, 2 vCPUs):
# about 2 s of every LAMMPS run; importing VTK for a pyvista picture is a second or more.
KEEP_CALLS = 200
_KEPT: dict = {}  # name -> {"pool", "calls", "pid"}


def _pool(keep):
    if not keep:
        return _new_pool()
    k = _KEPT.get(_name(keep))
    if k is None or k["pid"] != os.getpid() or k["calls"] >= KEEP_CALLS:
        discard(keep)
        k = _KEPT[_name(keep)] = dict(pool=_new_pool(), calls=0, pid=os.getpid())
    k["calls"] += 1
    return k["pool"]


def _new_pool():
    # the child ignores Ctrl-C (its parent kills it) and dies with what it started on SIGTERM
    return ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn"), initializer=worker)


def _discard_all():
    for name in list(_KEPT):
        discard(name)


# A spawned process (a report worker) joins its live children when it exits, before the
# interpreter's atexit hooks would tell a kept child to stop: end them first. Finalizers with
# exitpriority >= 0 run before that join, the highest first; 100 puts this one ahead of the
# call queues' own (10), which close the queue that the stop message travels on.
mp.util.Finalize(None, _discard_all, exitpriority=100)


def _name(keep) -> str:
    return "engine" if keep is True else str(keep)


def discard(keep=True, kill: bool = False):
    """Shut the long-lived child `keep` down (kill: at once, e.g. after a timeout; a benchmark
    ends its own once it is done with it)."""
    k = _KEPT.pop(_name(keep), None)
    if k is not None and k["pid"] == os.getpid():
        if kill:
            for p in list((k["pool"]._processes or {}).values()):
                kill_tree(p.pid)
        k["pool"].shutdown(wait=not kill, cancel_futures=True)


def _kill(pool, keep):
    """Kill the child running a call, with everything it started."""
    if keep:
        discard(keep, kill=True)
    else:
        for p in list((pool._processes or {}).values()):
            kill_tree(p.pid)


def run_isolated(fn, *args, timeout: float | None = None, keep: bool | str = False):
    """fn(*args) in a spawned child process; returns its value or raises EngineError.

    fn and args must be picklable (a module-level function and plain data). timeout: seconds
    (default DEFAULT_TIMEOUT); the child is killed when it runs longer. keep: run in this
    process's long-lived child of that name (True: "engine", the LAMMPS runs, whose library is
    then loaded once, not once a run; "render": the pyvista pictures) instead of a fresh one;
    fn must then leave no state behind (each LAMMPS run opens and closes its own instance).
    Only a run that succeeded leaves the child for the next: an error, a crash, an abort or a
    timeout ends it and the next call starts a new one, so one failing run is still that
    run's error only and cannot poison the runs after it.
    """
    timeout = DEFAULT_TIMEOUT if timeout is None else timeout
    pool = _pool(keep)
    try:
        with deferred():  # no signal in the child's start-up
            future = pool.submit(_call, fn, args)
        try:
            out = future.result(timeout=timeout)
        except BrokenProcessPool:
            if keep:
                discard(keep)
            raise EngineError("the engine's process died (crash or abort)") from None
        except TimeoutError:
            _kill(pool, keep)
            raise EngineError(f"the engine did not finish within {timeout:g} s (killed)") from None
        except BaseException:  # Ctrl-C, SIGTERM: the engine stops with this process, at once
            _kill(pool, keep)
            raise
    finally:
        if not keep:
            pool.shutdown(wait=True)
    if out[0] == "error":
        if keep:  # an engine's failure may poison its process (docs/lammps.md): not reused
            discard(keep)
        raise EngineError(out[1])
    return out[1]
