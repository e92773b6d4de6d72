"""Where the units of work run: this process, a local process pool, or a dask cluster.

A command describes its work as *plans*: generators that yield batches of `Task`s (plain,
picklable calls of module-level functions) or of other plans, receive their results in batch
order, and return a value (a result row). `drive` runs many plans at once on a
`concurrent.futures.Executor` — `Inline` (this process, one task after another, exactly what
partival always did), a `ProcessPoolExecutor` (`-j N`) or a dask client's futures
(`--scheduler tcp://host:8786` or `local`) — so nothing here schedules: it only keeps at most
one task per worker in flight (so a task's wall-clock limit starts when it starts), answers a
task from the content-addressed store when it can (partival.validate.cache), and hands each result to
its plan. Results never depend on the order in which tasks finish: a plan reads its batch in
the order it yielded it.

A task that raises returns the error as data (the worker's exception, rebuilt here with its
message); a task that hangs past `timeout` or kills its worker is that task's error (the pool is
restarted and the other tasks it held are run again, one at a time when a crash is to be
pinned on one of them); Ctrl-C or SIGTERM (KeyboardInterrupt, partival.validate.interrupt) cancels what is
queued, kills the workers with everything they started and propagates, after every finished
result has been stored; a task or plan that ends after one arrived has no result.
"""
from __future__ import annotations

import logging
import multiprocessing as mp
import os
import platform
import sys
import threading
import time
import traceback
from collections import deque
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any, Callable

from partival.reference.schema import SceneError
from . import interrupt

DEFAULT_TIMEOUT = float(os.environ.get("PARTIVAL_TASK_TIMEOUT", "3600"))


# --- tasks and their results -------------------------------------------------------------------

@dataclass
class Task:
    """One unit of work: fn(*args) in a worker. key: its content key (None: never stored);
    label: what the progress line and an error name; env: environment variables the call
    needs (e.g. PARTIVAL_LAMMPS_NP), set in the worker around it."""

    fn: Callable
    args: tuple
    key: str | None = None
    label: str = ""
    env: dict = field(default_factory=dict)
    accept: Callable | None = None  # accept(stored result) -> bool: is what was stored still usable
    shrink: Callable | None = None  # shrink(value) -> what the store keeps of a value
    # group: tasks that build the same compiled code (kernel_group: an engine and a method, whose
    # numba kernels the first run to compile them writes to the disk cache); see _Driver._next
    group: str = ""


def kernel_group(engine: str, scene) -> str:
    """The Task.group of an engine's runs of a scene's method: they share its compiled kernels."""
    return f"{engine} {scene.method}"


@dataclass(frozen=True)
class SceneRef:
    """A scene as plain data (Scene holds read-only mappings, which do not pickle)."""

    path: str
    id: str
    raw: dict
    renamed: tuple = ()  # the deprecation notes of the scene (its raw has the new keys only)

    def load(self):
        from dataclasses import replace
        from partival.reference.scene import from_dict
        return replace(from_dict(self.raw, self.path, self.id), renamed=self.renamed)


def portable(arg):
    """Scenes inside task arguments as SceneRef (lists and tuples walked)."""
    from partival.reference.scene import Scene, thaw
    if isinstance(arg, Scene):
        return SceneRef(arg.path, arg.id, thaw(arg.raw), arg.renamed)
    if isinstance(arg, (list, tuple)):
        return type(arg)(portable(a) for a in arg)
    return arg


def _local(arg):
    if isinstance(arg, SceneRef):
        return arg.load()
    if isinstance(arg, (list, tuple)):
        return type(arg)(_local(a) for a in arg)
    return arg


HOST = platform.node()


def execute(fn, args, env=None) -> dict:
    """Run one task (in a worker, or here): {ok, value | error, wall_s, host, pid}."""
    saved = {k: os.environ.get(k) for k in (env or {})}
    os.environ.update({k: str(v) for k, v in (env or {}).items()})
    t0 = time.perf_counter()
    try:
        value = fn(*_local(args))
        out = dict(ok=True, value=value, wall_s=time.perf_counter() - t0, host=HOST, pid=os.getpid())
    except Exception as e:  # the task's own error, returned as data (exceptions may not pickle)
        out = dict(ok=False, error=describe(e), wall_s=time.perf_counter() - t0, host=HOST,
                   pid=os.getpid())
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    interrupt.check()  # an engine may have swallowed the interrupt into its own error
    return out


def describe(e: BaseException) -> dict:
    """An exception as plain data that `rebuild` turns back into an equal exception."""
    from partival.reference.trajectory import Diverged
    out = dict(type=type(e).__name__, message=str(e), traceback=traceback.format_exc(limit=4))
    if isinstance(e, SceneError):
        out["scene_error"] = [e.path, e.key, e.message, list(e.choices)]
    if isinstance(e, Diverged):
        out["diverged"] = [e.step, e.time, e.reason]
    if type(e).__name__ == "ContractError":
        out["contract"] = [e.method, e.field, e.rule]
    return out


class TaskError(RuntimeError):
    """A task's exception of a type not rebuilt exactly (its class name is kept); or a task
    that never returned (killed at its time limit, its worker died)."""

    remote_traceback = ""


_TYPES: dict[str, type] = {}


def rebuild(err: dict) -> BaseException:
    """The exception a task raised, as raised here: SceneError, Diverged, EngineError and
    Unmeasurable as themselves, any other as a TaskError subclass of the same name."""
    from partival.reference.trajectory import Diverged
    from .adapters.child import EngineError
    from .observables import Unmeasurable
    if "scene_error" in err:
        path, key, message, choices = err["scene_error"]
        return SceneError(path, key, message, choices)
    if "diverged" in err:
        return Diverged(*err["diverged"])
    if "contract" in err:
        from .observables.contract import ContractError
        return ContractError(*err["contract"])
    known = {"EngineError": EngineError, "Unmeasurable": Unmeasurable}
    if err["type"] in known:
        return known[err["type"]](err["message"])
    cls = _TYPES.setdefault(err["type"], type(err["type"], (TaskError,), {}))
    e = cls(err["message"])
    e.remote_traceback = err.get("traceback", "")
    return e


def value(result: dict):
    """A task result's value, or its error raised here."""
    if result["ok"]:
        return result["value"]
    raise rebuild(result["error"])


@dataclass
class Outcome:
    """What a plan given to `drive` came to: its return value, or the exception it raised."""

    value: Any = None
    error: BaseException | None = None

    def get(self):
        if self.error is not None:
            raise self.error
        return self.value


# --- executors ---------------------------------------------------------------------------------

class Inline(Executor):
    """Runs each task in this process when it is submitted (one after another)."""

    workers = 1
    kind = "serial (this process)"

    def kill(self):
        pass  # nothing runs elsewhere

    restart = kill

    def submit(self, fn, /, *args, **kwargs):
        f = Future()
        try:
            f.set_result(fn(*args, **kwargs))
        except Exception as e:
            f.set_exception(e)
        return f


class Local:
    """A ProcessPoolExecutor of `workers` spawned processes that can be restarted when one of
    its tasks hangs or kills its worker."""

    def __init__(self, workers: int):
        self.workers = workers
        self.kind = f"local process pool, {workers} workers"
        self.pool = self._new()

    def _new(self):
        return ProcessPoolExecutor(max_workers=self.workers, mp_context=mp.get_context("spawn"),
                                   initializer=interrupt.worker)

    def submit(self, fn, *args):
        with interrupt.deferred():  # a worker it starts gets no signal before its initializer
            return self.pool.submit(fn, *args)

    def restart(self):
        """Kill every worker (a hung task cannot be stopped alone) and start a fresh pool."""
        self.kill()
        self.pool = self._new()

    def kill(self):
        """End every worker with all it started (engine children, mpiexec and its ranks)."""
        procs = list((self.pool._processes or {}).values())
        interrupt.end_workers(procs)
        self.pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            p.join(5)

    def shutdown(self):
        self.pool.shutdown(wait=True, cancel_futures=True)


class Dask:
    """A dask.distributed cluster: `address` is a scheduler address (tcp://host:8786) or "local"
    (a LocalCluster of `workers` processes, one thread each). A task past its time limit is
    stopped by restarting the worker that runs it (through its nanny, as `dask worker` and
    LocalCluster start them); dask runs that worker's other tasks again."""

    def __init__(self, address: str, workers: int):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise SceneError("--scheduler", "", "dask.distributed is not installed (pip install "
                             "'partival[dask]')") from None
        self.cluster = None
        if address != "local":
            _reachable(address)
        try:
            if address == "local":
                # the HTTP server starts even with dashboard_address None (on 8787, or another port
                # with a warning when a cluster has it): one the OS picks, on 127.0.0.1 as the rest
                # and its logs are dask's internals (a task cancelled at its time limit; a worker's
                # heartbeat meeting the scheduler closed first, a traceback at the end of a
                # report): what matters comes back as each task's result or error
                self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                            dashboard_address=":0", silence_logs=logging.CRITICAL)
                self.client = Client(self.cluster)
            else:
                self.client = Client(address, timeout=30)
        except OSError as e:
            raise SceneError("--scheduler", "", f"cannot reach the dask scheduler {address!r}: {e}") from None
        self.workers = max(1, sum(self.client.nthreads().values()))
        self.kind = (f"dask LocalCluster, {self.workers} workers" if self.cluster else
                     f"dask cluster at {address}, {self.workers} worker threads")
        self.running: dict[Future, Any] = {}  # our future -> the dask future (its key, its worker)
        self.restarting, self.restarts = set(), []  # workers being restarted, the threads doing it
        self.closed = False

    def submit(self, fn, *args):
        d = self.client.submit(fn, *args, pure=False)
        f = Future()
        self.running[f] = d
        d.add_done_callback(lambda d, f=f: self._settle(d, f))
        return f

    def _settle(self, d, f):
        """In dask's callback thread: the dask future's outcome to ours (unless cancelled)."""
        self.running.pop(f, None)
        try:
            f.set_result(d.result())
        except BaseException as e:
            try:
                f.set_exception(e)
            except Exception:  # InvalidStateError: it was cancelled (stopped at its time limit)
                pass

    def stop(self, futures):
        """Stop the tasks of `futures` (past their time limit): cancel them and restart the
        workers that run them, in the background (a restart takes seconds; the report goes on)."""
        ds = [d for d in (self.running.pop(f, None) for f in futures) if d is not None]
        keys = {d.key for d in ds}
        on = [w for w, ks in self.client.processing().items() if keys & set(ks) and w not in self.restarting]
        self.client.cancel(ds)
        if on:
            self.restarting.update(on)
            t = threading.Thread(target=self._restart, args=(on,), daemon=True)
            t.start()
            self.restarts.append(t)

    def _restart(self, workers):
        try:
            status = self.client.restart_workers(workers, timeout=120, raise_for_error=False)
        except Exception as e:  # e.g. a worker without a nanny cannot be restarted
            status = {w: f"{type(e).__name__}: {e}" for w in workers}
        finally:
            self.restarting.difference_update(workers)
        bad = {w: s for w, s in status.items() if s not in ("OK", "removed")}
        if bad:
            print(f"warning: dask workers running a task past --timeout could not be restarted: {bad}; "
                  "the task may run on there", file=sys.stderr)

    def restart(self):
        pass  # a dead dask worker is replaced by its nanny, its tasks run again by the scheduler

    def kill(self):
        self.shutdown(wait=False)

    def shutdown(self, wait=True):
        """wait: for the workers being restarted (a late task's) to be back, up to 2 min. Once
        (Ctrl-C kills the pool in drive and again as the session ends)."""
        if self.closed:
            return
        self.closed = True
        try:
            self.client.cancel(list(self.running.copy().values()))  # copy: _settle pops from it
            for t in self.restarts if wait else ():
                t.join(130)
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()


def _reachable(address: str):
    """Refuse, at once, an address that is not a dask scheduler's form, or a tcp one where
    nothing listens (dask itself retries a refused connection for 30 s)."""
    import socket
    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port
    from distributed.comm.registry import backends
    choices = ("local", "tcp://host:port")
    try:
        scheme, loc = parse_address(address)
        if scheme not in backends:
            raise ValueError(f"unknown protocol {scheme!r} (dask knows {', '.join(sorted(backends))})")
        host, port = parse_host_port(loc) if scheme in ("tcp", "tls") else (None, None)
    except (ValueError, TypeError) as e:
        raise SceneError("--scheduler", "", f"{address!r} is not a dask scheduler address: {e}", choices) from None
    if scheme == "tcp":
        try:
            socket.create_connection((host or "127.0.0.1", port), timeout=10).close()
        except OSError as e:
            raise SceneError("--scheduler", "", f"cannot reach the dask scheduler {address!r}: {e}") from None


def make_pool(jobs: int = 1, scheduler: str | None = None, isolate: bool = False):
    """The executor for `-j jobs` / `--scheduler`: Inline for one job (unless isolate: a task
    time limit needs a worker process that can be killed), else Local or Dask."""
    if scheduler is not None:  # '' too: refused, not silently this process
        return Dask(scheduler, jobs)
    if jobs <= 1 and not isolate:
        return Inline()
    return Local(max(1, jobs))


# --- driving plans ------------------------------------------------------------------------------

class _Node:
    __slots__ = ("gen", "parent", "slot", "items", "results", "pending", "top", "lane")

    def __init__(self, gen, parent=None, slot=0, top=None, lane=0):
        self.gen, self.parent, self.slot, self.top = gen, parent, slot, top
        self.lane = parent.lane if parent is not None else lane
        self.items, self.results, self.pending = [], [], 0


def drive(plans, pool, store=None, timeout: float | None = None, capacity: int | None = None,
          on_done=None, on_task=None, on_new=None, env=None, lanes=None) -> list[Outcome]:
    """Run every plan to its end; returns their Outcomes in the order given.

    pool: Inline, Local or Dask; store: a partival.validate.cache.Cache (None: nothing reused or kept);
    timeout: wall-clock limit of one task, s (None: none; ignored in this process);
    capacity: tasks in flight at once (1 for timing phases; default two per worker, so that a
    worker finds its next task queued while this process stores the last result and plans the
    next; one per worker with a timeout, whose clock starts at submission, or with timed lanes);
    on_done(i, outcome) as each plan ends; on_task(task, result) as each task result arrives
    (from a worker or the store); on_new(task) as each task is planned; env: environment
    variables of every task; lanes: per plan 0 (ordinary) or 1 (timed): at most one timed task
    in flight at a time, on a worker kept for it while timed work remains, the ordinary tasks on
    the other workers (one worker, or capacity 1: the plans in order, as without lanes).
    """
    if capacity is None:
        queue = timeout is None and not any(lanes or []) and not isinstance(pool, Inline)
        capacity = pool.workers * (2 if queue else 1)
    d = _Driver(pool, store, timeout, capacity, on_done, on_task)
    d.on_new, d.env = on_new, dict(env or {})
    return d.run(plans, lanes)


class _Driver:
    def __init__(self, pool, store, timeout, capacity, on_done, on_task):
        self.pool, self.store, self.timeout, self.capacity = pool, store, timeout, capacity
        self.on_done, self.on_task = on_done, on_task
        self.ready, self.inflight, self.suspects = (deque(), deque()), {}, deque()
        self.inline = isinstance(pool, Inline)
        self.warm = set()  # groups of which a task has finished

    def run(self, plans, lanes=None):
        plans = list(plans)
        self.outcomes = [None] * len(plans)
        lanes = list(lanes or [0] * len(plans))
        if self.capacity < 2:  # nothing runs beside anything: one queue, in the order given
            lanes = [0] * len(plans)
        todo = (deque((i, p) for i, p in enumerate(plans) if lanes[i] == 0),
                deque((i, p) for i, p in enumerate(plans) if lanes[i] == 1))
        try:
            while any(todo) or any(self.ready) or self.inflight or self.suspects:
                self._fill(todo)
                if self.inflight:
                    self._collect()
        except BaseException:
            self._abort()
            raise
        return self.outcomes

    def _fill(self, todo):
        while True:
            if self.suspects:  # a task suspected of killing its worker runs alone
                if not self.inflight:
                    self._submit(*self.suspects.popleft(), tries=1)
                break
            timed = sum(1 for n, *_ in self.inflight.values() if n.lane == 1)
            ordinary = len(self.inflight) - timed
            # while timed work remains, one worker is kept for it
            keep = 1 if (timed or self.ready[1] or todo[1]) else 0
            lane = 1 if (not timed and (self.ready[1] or todo[1])
                         and len(self.inflight) < self.capacity) else \
                0 if ordinary < self.capacity - keep and (self.ready[0] or todo[0]) else None
            if lane is None:
                break
            k = self._next(self.ready[lane], more=bool(todo[lane]))
            if k is not None:
                item = self.ready[lane][k]
                del self.ready[lane][k]
                self._submit(*item)
            else:
                i, gen = todo[lane].popleft()
                self._advance(_Node(gen, top=i, lane=lane), None)

    def _next(self, ready, more: bool):
        """The position in `ready` of the task to start next, or None to plan the next plan
        first (more: there is one). In order, except that a task whose group has no finished
        task yet waits while another of its group runs: two workers compiling the same kernels
        at once (a case's run and its convergence levels) pay the compilation twice, where the
        second, started after the first finished, loads it from numba's cache (a cold
        lattice-gas case compiles for 15-35 s)."""
        busy = {t.group for _, _, t, _, _ in self.inflight.values() if t.group}
        for k, (_, _, task, *_) in enumerate(ready):
            if not task.group or task.group in self.warm or task.group not in busy:
                return k
        return None if more else (0 if ready else None)

    def _submit(self, node, slot, task, tries=0):
        args = task.args if self.inline else portable(task.args)
        try:
            f = self.pool.submit(execute, task.fn, args, {**self.env, **task.env})
        except (BrokenProcessPool, OSError):
            # OSError: a worker died and the pool closed its queues before it marked itself
            # broken (the replacement worker cannot be started): the same as broken
            self.pool.restart()
            f = self.pool.submit(execute, task.fn, args, {**self.env, **task.env})
        self.inflight[f] = (node, slot, task, time.monotonic(), tries)

    def _collect(self):
        deadline = None if (self.timeout is None or self.inline) else \
            min(t0 for (_, _, _, t0, _) in self.inflight.values()) + self.timeout
        wait_s = None if deadline is None else max(0.0, deadline - time.monotonic())
        done, _ = wait(list(self.inflight), timeout=wait_s, return_when=FIRST_COMPLETED)
        broken = []
        for f in done:
            node, slot, task, t0, tries = self.inflight.pop(f)
            try:
                res = f.result()
            except BrokenProcessPool:
                broken.append((node, slot, task, tries))
                continue
            except Exception as e:  # the call never ran (e.g. could not be sent)
                res = dict(ok=False, error=describe(e), wall_s=0.0, host=None, pid=None)
            self._finish_task(node, slot, task, res)
        if broken:
            self._broken(broken)
        self._expire()

    def _broken(self, broken):
        """A worker died: every task it was running failed with it. Run them again one at a
        time; one that kills its worker when alone is that task's error."""
        others = [(n, s, t, tries) for f, (n, s, t, _, tries) in self.inflight.items()]
        self.inflight.clear()
        self.pool.restart()
        for node, slot, task, tries in broken + others:
            if tries >= 1 and len(broken) == 1:
                self._finish_task(node, slot, task, _failed(
                    task, "its worker process died (a crash or abort in the engine)"))
            else:
                self.suspects.append((node, slot, task))

    def _expire(self):
        if self.timeout is None or self.inline:
            return
        now = time.monotonic()
        late = [f for f, (_, _, _, t0, _) in self.inflight.items() if now - t0 > self.timeout]
        if not late:
            return
        if isinstance(self.pool, Dask):
            self.pool.stop(late)
        for f in late:
            node, slot, task, _, _ = self.inflight.pop(f)
            f.cancel()
            self._finish_task(node, slot, task, _failed(
                task, f"did not finish within {self.timeout:g} s (stopped; --timeout sets the limit)"))
        if isinstance(self.pool, Local):  # the hung worker cannot be stopped alone
            again = [(n, s, t) for (n, s, t, _, _) in self.inflight.values()]
            self.inflight.clear()
            self.pool.restart()
            for item in reversed(again):
                self.ready[item[0].lane].appendleft(item)

    def _finish_task(self, node, slot, task, res):
        if task.group:
            self.warm.add(task.group)
        if self.store is not None and task.key:
            res = self.store.keep(task, res)
        if self.on_task:
            self.on_task(task, res)
        self._deliver(node, slot, res)

    def _deliver(self, node, slot, result):
        node.results[slot] = result
        node.pending -= 1
        if node.pending == 0:
            self._advance(node, node.results)

    def _advance(self, node, sent):
        while True:
            try:
                batch = node.gen.send(sent) if sent is not None else next(node.gen)
            except StopIteration as s:
                return self._end(node, Outcome(value=s.value))
            except Exception as e:
                return self._end(node, Outcome(error=e))
            batch = list(batch)
            if not batch:
                sent = []
                continue
            node.items, node.results, node.pending = batch, [None] * len(batch), len(batch) + 1
            for i, item in enumerate(batch):
                if isinstance(item, Task):
                    if self.on_new:
                        self.on_new(item)
                    hit = self.store.find(item) if (self.store is not None and item.key) else None
                    if hit is not None and item.accept is not None and not item.accept(hit):
                        hit = None
                    if hit is not None:
                        if self.on_task:
                            self.on_task(item, hit)
                        node.results[i] = hit
                        node.pending -= 1
                    else:
                        self.ready[node.lane].append((node, i, item))
                else:
                    self._advance(_Node(item, node, i), None)
            node.pending -= 1  # the sentinel: the batch is fully handed out
            if node.pending:
                return
            sent = node.results

    def _end(self, node, outcome):
        interrupt.check()  # a plan that ends after Ctrl-C or SIGTERM has no outcome
        if node.parent is None:
            self.outcomes[node.top] = outcome
            if self.on_done:
                self.on_done(node.top, outcome)
        else:
            node.parent.results[node.slot] = outcome
            node.parent.pending -= 1
            if node.parent.pending == 0:
                self._advance(node.parent, node.parent.results)

    def _abort(self):
        # a process pool's kill cancels its queue itself; a future cancelled here, beside its
        # manager thread, is an InvalidStateError traceback there when the pool breaks (3.11)
        if not isinstance(self.pool, Local):
            for f in list(self.inflight):
                f.cancel()
        self.inflight.clear()
        for q in self.ready:
            q.clear()
        if not self.inline:
            self.pool.kill()


def _failed(task, why) -> dict:
    from .adapters.child import EngineError
    err = describe(EngineError(f"{task.label or task.fn.__name__}: {why}"))
    return dict(ok=False, error=err, wall_s=0.0, host=None, pid=None, transient=True)
