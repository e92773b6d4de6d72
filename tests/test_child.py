"""External engines run in a child process: a crash is one case's error with the reason."""
import os

import pytest

from partival.validate.adapters.child import EngineError, run_isolated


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
    from partival.validate.adapters import child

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
    child.discard()


def _uses_kept_child(x):
    return run_isolated(_ok, x, keep=True) + run_isolated(_ok, x, keep="render")


def test_a_worker_with_kept_children_exits_when_its_pool_shuts_down():
    """A spawned worker joins its live children as it exits: its kept children are ended
    first, or the pool's shutdown (the end of every report) would wait for ever."""
    import subprocess
    import sys

    code = ("from concurrent.futures import ProcessPoolExecutor\n"
            "import multiprocessing as mp\n"
            "from tests.test_child import _uses_kept_child\n"
            "if __name__ == '__main__':\n"
            "    with ProcessPoolExecutor(2, mp_context=mp.get_context('spawn')) as pool:\n"
            "        print(sum(pool.map(_uses_kept_child, [1, 2, 3, 4])))\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert p.returncode == 0, p.stderr
    assert p.stdout.split()[-1] == "40"  # sum of 2x + 2x over x = 1..4


def _prints():
    print("Compiling... (an engine talking on stdout)")
    os.write(1, b"and at the C level\n")
    return 7


def test_what_a_child_prints_goes_to_stderr_not_into_the_json_on_stdout(capfd):
    assert run_isolated(_prints) == 7
    out, err = capfd.readouterr()
    assert "Compiling" not in out and "C level" not in out
    assert "Compiling" in err and "C level" in err


def _hash_of(s):
    import sys
    return hash(s), sys.flags.hash_randomization


def test_children_hash_strings_alike_so_that_generated_code_is_the_same_in_each():
    """Every child starts unsalted (PYTHONHASHSEED=0 unless set): pystencils writes a kernel's
    wrapper in set order, and salted hashing made each lbmpy child write other C for the same
    kernel, past pystencils' compiled-module cache (partival.validate.adapters.child._start_env)."""
    a, b = run_isolated(_hash_of, "partival"), run_isolated(_hash_of, "partival")
    assert a == b and a[1] == 0
