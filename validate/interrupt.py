"""Stopping: Ctrl-C (SIGINT) and SIGTERM (what CI runners, batch schedulers and `timeout` send)
take one path, and every process partival started dies with it.

In the main process (`handled`) both signals raise `Interrupted`, a KeyboardInterrupt: every
`except KeyboardInterrupt` (keep the finished rows in the store, stop the workers) applies to
both, and the command exits 128 + the signal's number (130, 143) with one line. The signal is
also noted, because an extension may swallow the exception: numba turns a KeyboardInterrupt
raised while it boxes a kernel's result into "SystemError: CPUDispatcher(...) returned a result
with an exception set", which would otherwise become an error row. A task or plan that ends
after a noted signal has no result (`check`). One raised where Python cannot pass it on (a
weakref callback, a __del__) is raised again a moment later. A second signal while the first is
being handled, or one during a store write (`held`), is only noted, so that the finished rows
still get written.

A worker process or engine child ignores SIGINT (the main process stops it) and on SIGTERM
ends its own descendants before it exits (`worker`, `end_workers`); it starts with both signals
blocked (`deferred`), so that none lands in its start-up. `kill_tree` ends a process and every
descendant, whatever session or process group it put itself in (mpiexec's proxy and each of its
ranks sit in a session of their own, out of reach of a process-group kill): it freezes the tree
from the top down with SIGSTOP, so that nothing forks away meanwhile, then kills it.
`run_program` is subprocess.run for external programs (mpiexec, lmp, bgolly, plug-ins) that
ends the program's tree on a timeout or an interrupt.
"""
from __future__ import annotations

import multiprocessing.connection
import multiprocessing.util
import os
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager

SIGNALS = (signal.SIGINT, signal.SIGTERM)
_NOTED = {"signum": 0, "armed": False}


class Interrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM in the main process; signum: which (the exit status is 128 + signum)."""

    def __init__(self, signum: int = signal.SIGINT):
        self.signum = int(signum)
        super().__init__(signal.Signals(self.signum).name)

    def __reduce__(self):
        return Interrupted, (self.signum,)


def _on_signal(signum, frame):
    _NOTED["signum"] = _NOTED["signum"] or signum
    if _NOTED["armed"]:
        _NOTED["armed"] = False
        raise Interrupted(_NOTED["signum"])


def _unraisable(hook):
    def on(u):
        if not isinstance(u.exc_value, Interrupted):
            return hook(u)
        # raised where Python cannot pass it on (a weakref callback, a __del__, a ctypes callback):
        # raise it again from the code around, by the same signal a moment later (not from in here)
        _NOTED["armed"] = True
        t = threading.Timer(0.05, _again, (u.exc_value.signum,))
        t.daemon = True
        t.start()
    return on


def _again(signum):
    if _NOTED["armed"]:  # still unraised, and still in `handled`
        os.kill(os.getpid(), signum)


@contextmanager
def handled():
    """While the block runs (in the main thread), SIGINT and SIGTERM raise Interrupted; a signal
    that was ignored when partival started (`nohup`, `cmd &` in a script) stays ignored."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    saved, hook = {s: signal.getsignal(s) for s in SIGNALS}, sys.unraisablehook
    _NOTED.update(signum=0, armed=True)
    sys.unraisablehook = _unraisable(hook)
    for s, h in saved.items():
        if h is not signal.SIG_IGN:
            signal.signal(s, _on_signal)
    try:
        yield
    finally:
        for s, h in saved.items():
            signal.signal(s, h)
        sys.unraisablehook = hook
        _NOTED.update(signum=0, armed=False)


@contextmanager
def held():
    """A signal while the block runs (a store write) is raised once it has run."""
    armed, _NOTED["armed"] = _NOTED["armed"], False
    try:
        yield
    finally:
        _NOTED["armed"] = armed
        if armed and _NOTED["signum"]:
            _NOTED["armed"] = False
            raise Interrupted(_NOTED["signum"])


def check():
    """Raise Interrupted when a signal was noted: what ended after it is not trusted."""
    if _NOTED["signum"]:
        raise Interrupted(_NOTED["signum"])


def status(e: KeyboardInterrupt) -> int:
    """The exit status of a command stopped by `e`: 130 (Ctrl-C), 143 (SIGTERM)."""
    return 128 + getattr(e, "signum", signal.SIGINT)


@contextmanager
def deferred():
    """SIGINT and SIGTERM blocked while the block runs (they arrive after it). A process started
    in it inherits the mask, so that neither lands in its start-up, before `worker` has set what
    they do there (a KeyboardInterrupt traceback on stderr otherwise)."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def worker():
    """In a worker or engine child (a pool initializer; started under `deferred`): Ctrl-C, which
    a terminal sends its whole process group, is the main process's to handle; SIGTERM (a process
    group signalled, the pool ending a broken worker) ends this process with all it started."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _end_worker)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)


def _end_worker(signum, frame):
    kill_tree(os.getpid(), itself=False)
    try:  # what exit would run: the semaphores this process made are removed (else the resource
        multiprocessing.util._run_finalizers(0)  # tracker warns of leaks on stderr), kept children shut
    finally:
        os._exit(128 + signum)


def end_workers(procs, grace: float = 3.0):
    """End worker processes (multiprocessing.Process) with everything they started: what each
    started at once, each worker by SIGTERM (`worker`: it removes its semaphores), by SIGKILL with
    its tree when it has not gone within `grace` s (a task in a compiled kernel notices no signal)."""
    procs = [p for p in procs if p.is_alive()]
    for p in procs:
        kill_tree(p.pid, itself=False)
        _send(p.pid, signal.SIGTERM)
    deadline, left = time.monotonic() + grace, {p.sentinel: p for p in procs}
    while left and time.monotonic() < deadline:
        for s in multiprocessing.connection.wait(list(left), deadline - time.monotonic()):
            left.pop(s)
    for p in left.values():
        kill_tree(p.pid)


def _children() -> dict[int, list[int]]:
    """parent pid -> child pids, from /proc (empty where there is none)."""
    out: dict[int, list[int]] = {}
    try:
        names = os.listdir("/proc")
    except OSError:
        return out
    for name in names:
        if name.isdigit():
            try:
                with open(f"/proc/{name}/stat", "rb") as f:
                    stat = f.read()
            except OSError:  # gone meanwhile
                continue
            ppid = int(stat[stat.rindex(b")") + 2:].split()[1])  # after "pid (comm) state"
            out.setdefault(ppid, []).append(int(name))
    return out


def _send(pid: int, sig: int):
    try:
        os.kill(pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def kill_tree(pid: int, itself: bool = True):
    """SIGKILL every descendant of pid (and pid, unless itself is False). Each generation is
    stopped before its children are looked up, so none escapes by forking meanwhile."""
    seen, todo = {pid}, [pid]
    while todo:
        for p in todo:
            if p != pid or itself:
                _send(p, signal.SIGSTOP)
        tree = _children()
        todo = [c for p in todo for c in tree.get(p, []) if c not in seen]
        seen.update(todo)
    for p in seen:
        if p != pid or itself:
            _send(p, signal.SIGKILL)


def run_program(argv, timeout: float | None = None, **kw) -> subprocess.CompletedProcess:
    """subprocess.run(argv, capture_output=True, text=True, ...) in a session of its own, whose
    process tree is killed when the call ends early: TimeoutExpired after timeout seconds, an
    interrupt, any error here."""
    with subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          start_new_session=True, **kw) as p:
        try:
            out, err = p.communicate(timeout=timeout)
        except BaseException:
            kill_tree(p.pid)
            p.wait()
            raise
        return subprocess.CompletedProcess(p.args, p.returncode, out, err)
