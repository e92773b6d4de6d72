"""External engines run in a child process: a crash is one case's error with the reason."""
import os

import pytest

from validate.adapters.child import EngineError, run_isolated


def _crash():
    os.abort()


def _raise():
    raise ValueError("bad pair_coeff")


def _ok(x):
    return x * 2


def test_child_returns_value():
    assert run_isolated(_ok, 21) == 42


def test_child_crash_is_an_engine_error():
    with pytest.raises(EngineError, match="died"):
        run_isolated(_crash)
    assert run_isolated(_ok, 1) == 2, "the next call runs normally"


def test_child_exception_keeps_its_message():
    with pytest.raises(EngineError, match="ValueError: bad pair_coeff"):
        run_isolated(_raise)


def _hang():
    import time
    time.sleep(60)


def test_child_that_hangs_is_killed_at_its_timeout():
    import time
    t0 = time.perf_counter()
    with pytest.raises(EngineError, match="did not finish within 2 s"):
        run_isolated(_hang, timeout=2)
    assert time.perf_counter() - t0 < 30
    assert run_isolated(_ok, 3) == 6


def _pid():
    return os.getpid()


def test_a_kept_child_serves_many_runs_and_is_replaced_after_a_failure():
    """keep=True: the LAMMPS runs share one long-lived child (the library loads once); an
    engine error, a crash or a timeout ends it, that run's error only, and the next run gets a
    new child (a failed LAMMPS instance can poison its process)."""
    from validate.adapters import child

    a, b = run_isolated(_pid, keep=True), run_isolated(_pid, keep=True)
    assert a == b != os.getpid()
    with pytest.raises(EngineError, match="ValueError: bad pair_coeff"):
        run_isolated(_raise, keep=True)
    b = run_isolated(_pid, keep=True)
    assert b != a, "an engine's own error ends the child"
    with pytest.raises(EngineError, match="died"):
        run_isolated(_crash, keep=True)
    c = run_isolated(_pid, keep=True)
    assert c not in (a, b)
    with pytest.raises(EngineError, match="did not finish within 2 s"):
        run_isolated(_hang, timeout=2, keep=True)
    assert run_isolated(_pid, keep=True) not in (a, b, c)
    assert run_isolated(_pid) != run_isolated(_pid), "without keep every run has a fresh child"
    child._discard()
