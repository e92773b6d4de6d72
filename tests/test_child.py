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
