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


def run_isolated(fn, *args, timeout: float | None = None):
    """fn(*args) in a fresh spawned process; returns its value or raises EngineError.

    fn and args must be picklable (a module-level function and plain data). timeout: seconds
    (default DEFAULT_TIMEOUT); the child is killed when it runs longer.
    """
    timeout = DEFAULT_TIMEOUT if timeout is None else timeout
    with ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn")) as pool:
        future = pool.submit(_call, fn, args)
        try:
            out = future.result(timeout=timeout)
        except BrokenProcessPool:
            raise EngineError("the engine's process died (crash or abort)") from None
        except TimeoutError:
            for p in list(pool._processes.values()):
                p.kill()
            raise EngineError(f"the engine did not finish within {timeout:g} s (killed)") from None
    if out[0] == "error":
        raise EngineError(out[1])
    return out[1]
