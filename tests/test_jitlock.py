"""partival.reference.jitlock: a second process that reaches a kernel while another compiles it
waits and loads the first one's disk cache instead of compiling it again."""
import subprocess
import sys
import time

SCRIPT = """
import os, sys, time
if os.environ.get("WITH_LOCK"):
    import partival.reference.jitlock as J
    J.SCOPE = (os.environ["SCOPE"],)  # this test's kernel module in place of partival's
from numba.core import event
if os.environ.get("SLOW"):  # the first process takes its time compiling (inside the lock)
    class Slow(event.Listener):
        def on_start(self, ev):
            open("compiling", "w").close()
            time.sleep(float(os.environ["SLOW"]))
        def on_end(self, ev): pass
    event.register("numba:compile", Slow())
import kernel_under_test as k
k.f(3.0)
print(sum(k.f.stats.cache_hits.values()), sum(k.f.stats.cache_misses.values()))
"""
KERNEL = """
from numba import njit

@njit(cache=True)
def f(x):
    s = 0.0
    for i in range(10):
        s += x * i
    return s
"""


def _race(tmp_path, lock: bool, scope: str = "kernel_under_test"):
    (tmp_path / "kernel_under_test.py").write_text(KERNEL)
    (tmp_path / "race.py").write_text(SCRIPT)
    env = dict(PYTHONPATH=str(tmp_path), PATH="/usr/bin:/bin", NUMBA_CACHE_DIR=str(tmp_path / "nb"))
    if lock:
        env.update(WITH_LOCK="1", SCOPE=scope)
    first = subprocess.Popen([sys.executable, "race.py"], cwd=tmp_path, env=dict(env, SLOW="2"),
                             stdout=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while not (tmp_path / "compiling").exists():  # the first is inside its compilation
        assert first.poll() is None and time.monotonic() - t0 < 120
        time.sleep(0.05)
    second = subprocess.run([sys.executable, "race.py"], cwd=tmp_path, env=env, capture_output=True,
                            text=True, timeout=120)
    out_first, _ = first.communicate(timeout=120)
    assert first.returncode == 0 and second.returncode == 0, second.stderr
    return out_first.split(), second.stdout.split()


def test_the_second_process_loads_what_the_first_compiled(tmp_path):
    first, second = _race(tmp_path, lock=True)
    assert first == ["0", "1"]   # compiled (a cache miss)
    assert second == ["1", "0"]  # waited, then a cache hit: nothing compiled twice


def test_without_the_lock_both_compile(tmp_path):
    """The race the lock removes is real (so the test above tests the lock, not the timing)."""
    first, second = _race(tmp_path, lock=False)
    assert first == ["0", "1"] and second == ["0", "1"]


def test_a_kernel_outside_partival_compiles_as_numba_does(tmp_path):
    """A user's own kernel in a process that imports partival takes no lock (the scope here is
    partival's own modules, as by default)."""
    first, second = _race(tmp_path, lock=True, scope="partival.")
    assert first == ["0", "1"] and second == ["0", "1"]
