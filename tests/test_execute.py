"""The executor layer (partival.validate.execute, partival.validate.cache): results in the order planned whatever
order tasks finish in; a failing, hung or crashing task is that task's error; the content store
survives concurrent writers and a killed one."""
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from partival.validate.cache import Cache
from partival.validate.execute import Inline, Local, Task, drive

ROOT = Path(__file__).resolve().parent.parent


def square(x):
    time.sleep(0.05 * (x % 3))  # finish out of order
    return x * x


def boom(x):
    raise ValueError(f"bad {x}")


def hang(x):
    time.sleep(600)


def die(x):
    os._exit(3)  # the worker process dies, as on a segfault


def plan(fn, xs):
    res = yield [Task(fn, (x,), label=f"{fn.__name__} {x}") for x in xs]
    return [r["value"] if r["ok"] else r["error"]["message"] for r in res]


def nested():
    """A plan of plans and tasks: sub-plans run side by side, results in order."""
    got = yield [plan(square, [1, 2]), Task(square, (3,)), plan(square, [4])]
    return [got[0].get(), got[1]["value"], got[2].get()]


def test_one_bad_task_is_its_own_error_and_the_rest_finish():
    pool = Local(2)
    try:
        out = drive([plan(square, range(6)), plan(boom, [1]), plan(hang, [2]), plan(die, [3]),
                     plan(square, [7]), nested()], pool, timeout=4)
    finally:
        pool.shutdown()
    assert out[0].get() == [0, 1, 4, 9, 16, 25]
    assert out[1].get() == ["bad 1"]
    assert "did not finish within 4 s" in out[2].get()[0]
    assert "worker process died" in out[3].get()[0]
    assert out[4].get() == [49] and out[5].get() == [[1, 4], 9, [16]]
    assert [o.get() for o in drive([plan(square, range(6)), nested()], Inline())] == [out[0].get(), out[5].get()]


WRITER = """
import sys, time
from partival.validate.cache import Cache
c, tag = Cache(sys.argv[1]), sys.argv[2]
for i in range(int(sys.argv[3])):
    c.put(f"{i % 50:064x}", dict(result=dict(ok=True, value=[tag] * 2000 + [i % 50]), revision=tag,
                                 computed_at="now"))
"""


def test_store_keeps_whole_entries_with_two_writers_and_a_killed_one(tmp_path):
    run = lambda tag, n: subprocess.Popen([sys.executable, "-c", WRITER, str(tmp_path), tag, str(n)],  # noqa: E731
                                          cwd=ROOT)
    killed = run("killed", 100000)
    a, b = run("a", 300), run("b", 300)
    time.sleep(1.0)
    killed.kill()
    assert a.wait(60) == 0 and b.wait(60) == 0
    killed.wait(10)
    files = sorted(tmp_path.rglob("*.json"))
    assert len(files) == 50, "no entry lost"
    c = Cache(tmp_path)
    for f in files:
        entry = c.get(f.stem)  # whole JSON, the key it claims, one writer's content
        assert entry is not None and len(set(entry["result"]["value"][:-1])) == 1
        assert entry["result"]["value"][-1] == int(f.stem, 16)
    assert all(p.name.endswith(".tmp") for p in tmp_path.rglob("*") if p.is_file() and p.suffix != ".json")


def test_jsonl_store_with_two_concurrent_writers_loses_no_row(tmp_path):
    code = ("import sys\nfrom partival.validate.results import Store\ns = Store(sys.argv[1])\n"
            "for i in range(15):\n    s.record([dict(kind='run', case=f'{sys.argv[2]}.{i}', engine='e', status='pass')], 'run')\n")
    ps = [subprocess.Popen([sys.executable, "-c", code, str(tmp_path), t], cwd=ROOT) for t in ("a", "b")]
    assert all(p.wait(60) == 0 for p in ps)
    from partival.validate.results import Store
    lines = [json.loads(x) for f in tmp_path.glob("*.jsonl") for x in f.read_text().splitlines()]
    assert len(lines) == 30 and len(Store(tmp_path).runs()) == 30


def span(x):
    """(start, end, pid) of a short sleep."""
    t0 = time.time()
    time.sleep(0.15)
    return (t0, time.time(), os.getpid())


def test_timed_lane_one_task_at_a_time_beside_the_ordinary_work():
    """lanes: the timed plans' tasks run one at a time on one worker while the ordinary ones
    share the others; results in order as ever. Overlaps are counted from the tasks' own clocks."""
    pool = Local(3)
    try:
        out = drive([plan(span, range(8)), plan(span, range(4))], pool, lanes=[0, 1])
    finally:
        pool.shutdown()
    ordinary, timed = out[0].get(), out[1].get()

    def most_at_once(spans, until=float("inf")):
        edges = sorted([(a, 1) for a, _, _ in spans] + [(b, -1) for _, b, _ in spans])
        n = best = 0
        for t, d in edges:
            n += d
            if t < until:
                best = max(best, n)
        return best

    t_first, t_last = min(a for a, _, _ in timed), max(b for _, b, _ in timed)
    assert most_at_once(timed) == 1  # never two timed tasks at once
    # while timed work remains, one of the three workers is kept for it (after: all three)
    assert most_at_once(ordinary, until=t_last) <= 2
    assert any(a < t_last and b > t_first for a, b, _ in ordinary)  # they did run beside each other
    serial = drive([plan(span, range(2)), plan(span, range(2))], Inline(), lanes=[0, 1])
    assert [len(o.get()) for o in serial] == [2, 2]


def test_two_tasks_per_worker_in_flight_unless_timed_or_limited():
    """The parallel phases keep two tasks per worker in flight (a worker finds its next task
    queued while this process stores the last result); a timeout (its clock starts at
    submission), timed lanes and capacity 1 keep one per worker, or one in all."""
    import threading
    from concurrent.futures import ThreadPoolExecutor

    class Counting:
        workers, kind = 2, "threads"

        def __init__(self):
            self.ex, self.lock, self.now, self.most = ThreadPoolExecutor(2), threading.Lock(), 0, 0

        def submit(self, fn, *args):
            with self.lock:
                self.now += 1
                self.most = max(self.most, self.now)
            f = self.ex.submit(fn, *args)
            f.add_done_callback(self._done)
            return f

        def _done(self, f):
            with self.lock:
                self.now -= 1

        def shutdown(self):
            self.ex.shutdown()

    for kw, most in [({}, 4), ({"timeout": 60}, 2), ({"lanes": [0, 1]}, 2), ({"capacity": 1}, 1)]:
        pool = Counting()
        try:
            out = drive([plan(square, range(12)), plan(square, range(3))], pool, **kw)
        finally:
            pool.shutdown()
        assert out[0].get() == [x * x for x in range(12)] and out[1].get() == [0, 1, 4]
        assert pool.most == most, (kw, pool.most)


def grouped(fn, xs, group):
    res = yield [Task(fn, (x,), label=f"{fn.__name__} {x}", group=group) for x in xs]
    return [r["value"] for r in res]


def test_a_group_waits_for_its_first_task_while_other_work_runs():
    """Tasks of one group (an engine's compiled kernels for one method) do not start beside the
    group's first task: the second worker takes the next plan's work meanwhile, and once one
    task of the group has finished the rest run side by side. Without other work the group's
    tasks still run (never a stall); results in order as ever."""
    pool = Local(2)
    try:
        out = drive([grouped(span, range(4), "reference lattice_gas"), plan(span, range(3))], pool)
        alone = drive([grouped(span, range(3), "reference lbm")], pool)
    finally:
        pool.shutdown()
    group, other = out[0].get(), out[1].get()
    first = min(group)
    assert all(s[0] >= first[1] for s in group if s != first)  # none beside the first
    assert any(a < first[1] for a, _, _ in other)  # the other worker ran the next plan meanwhile
    rest = sorted(group)[1:]
    assert any(a < b0 for (a, _, _), (_, b0, _) in zip(rest[1:], rest))  # then side by side
    assert len(alone[0].get()) == 3


def whose(x):
    return os.getpid()


def test_timed_work_runs_in_one_process_of_its_own():
    """The session's timed phases (one task at a time) run in one worker process, so that a
    work-precision series warms up once: a process pool handed consecutive timed tasks to its
    two workers in turns (measured in a report), and each paid the series' warm-up. The parallel
    phases still use every worker."""
    from partival.validate.session import Session

    with Session(jobs=2) as s:
        timed = [o.get() for o in s.drive([plan(whose, range(6))], timing=True)][0]
        parallel = [o.get() for o in s.drive([plan(square, range(40))])][0]
        pids = {o.get()[0] for o in s.drive([plan(whose, range(1))] * 1)}
    assert len(set(timed)) == 1
    assert parallel == [x * x for x in range(40)]
    assert pids and set(timed).isdisjoint(pids)  # not one of the pool's workers
