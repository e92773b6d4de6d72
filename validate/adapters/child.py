"""Run an engine in a child process: a segfault or a hang there is one case's error.

The child is a plain subprocess (`python -c _BOOT`), not a multiprocessing one: a dask worker
is a daemonic process, and multiprocessing refuses children to those ("daemonic processes are
not allowed to have children"), so LAMMPS could not run on a dask cluster. Calls and answers
travel as length-prefixed pickles on the child's stdin and stdout; the child starts in a session
(process group) of its own, so that `kill_all` (or a timeout) ends it with every process it
started, and a child whose parent is gone ends itself.
"""
from __future__ import annotations

import multiprocessing.util
import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import threading
import time
import traceback


class EngineError(RuntimeError):
    """The external engine failed; the message says why (its own error, or how the child died)."""


# A hung engine must not stall every case after it: the default wall-clock limit of one child,
# in seconds (PARTIVAL_ENGINE_TIMEOUT overrides it; a call may pass its own).
DEFAULT_TIMEOUT = float(os.environ.get("PARTIVAL_ENGINE_TIMEOUT", "1800"))

# keep="<name>" (or True: "engine"): one long-lived child per name and process (per report
# worker), replaced after any failure or this many calls. Loading LAMMPS's library in a fresh
# child took 1.8-2.1 s a run against 0.2-0.8 s for the bare start (measured, 2 vCPUs): about
# 2 s of every LAMMPS run; importing VTK for a pyvista picture is a second or more.
KEEP_CALLS = 200

_HEAD = struct.Struct("<Q")  # the byte length of the pickle that follows
# the child's first message is the parent's sys.path, so that it imports the same modules
_BOOT = ("import os, pickle, sys\n"
         "i = os.fdopen(os.dup(0), 'rb'); o = os.fdopen(os.dup(1), 'wb')\n"
         "sys.path[:] = pickle.loads(i.read(int.from_bytes(i.read(8), 'little')))\n"
         "from partival.validate.adapters.child import _serve\n"
         "_serve(i, o)\n")


def _start_env() -> dict:
    """The environment a child starts with: this process's, with string hashing unsalted unless
    PYTHONHASHSEED is set, so that what a child generates in set order is the same in every child.
    Added for pystencils, which wrote a kernel's wrapper (its fields' shape checks) in set order, so
    that every new lbmpy child wrote other C for the same kernel and its compiled-module cache never
    answered (gcc on every build, 3-6 s of a 5-13 s lbmpy step, 2026-12-24). Most of that order
    followed memory addresses, not the salt: lbmpy_engine.stable_includes now has the fields
    written in name order, after which hash seeds 1, 2 and 3 built lbm.duct's and lbm.poiseuille's
    steps into the same modules (2026-12-25); the fixed seed stays for what else is ordered by it."""
    return dict(os.environ, PYTHONHASHSEED=os.environ.get("PYTHONHASHSEED", "0"))


class Died(Exception):
    """The child's pipe closed before its answer came."""


class _Child:
    """One child process, in a new session, serving calls one after another."""

    def __init__(self):
        self.proc = subprocess.Popen([sys.executable, "-c", _BOOT], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, bufsize=0, start_new_session=True,
                                     env=_start_env())
        self.owner, self.calls, self.lock = os.getpid(), 0, threading.Lock()
        _LIVE.add(self)
        self._send(sys.path)

    def _send(self, obj):
        blob = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
        data, fd = memoryview(_HEAD.pack(len(blob)) + blob), self.proc.stdin.fileno()
        try:
            while data:
                data = data[os.write(fd, data):]
        except OSError:  # BrokenPipeError: it died since its last call
            raise Died() from None

    def _recv(self, deadline: float):
        fd, buf, need, head = self.proc.stdout.fileno(), bytearray(), _HEAD.size, True
        p = select.poll()
        p.register(fd, select.POLLIN)
        while True:
            while len(buf) < need:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError
                if p.poll(left * 1000):
                    chunk = os.read(fd, min(need - len(buf), 1 << 20))
                    if not chunk:
                        raise Died()
                    buf += chunk
            if not head:
                return pickle.loads(buf)
            need, buf, head = _HEAD.unpack(buf)[0], bytearray(), False

    def call(self, fn, args, timeout: float):
        """("ok", value) or ("error", message, traceback); raises Died or TimeoutError."""
        self.calls += 1
        self._send((fn, args, dict(os.environ)))
        return self._recv(time.monotonic() + timeout)

    def why(self) -> str:
        """How the child ended (after Died)."""
        try:
            rc = self.proc.wait(5)
        except subprocess.TimeoutExpired:
            return ""
        if rc < 0:
            return f": {signal.Signals(-rc).name}"
        return f": exit status {rc}"

    def kill(self):
        """SIGKILL the child's process group (it and everything it started); does not wait,
        so that a signal handler may call it."""
        _LIVE.discard(self)
        if self.owner == os.getpid():
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass

    def close(self, wait: float = 5.0):
        """End the child: it exits when its input closes; killed after `wait` s."""
        if self.owner != os.getpid():
            return
        try:
            self.proc.stdin.close()
            self.proc.wait(wait)
        except (OSError, subprocess.TimeoutExpired):
            pass
        self.kill()
        self.proc.stdout.close()
        try:
            self.proc.wait(1)  # reap it
        except subprocess.TimeoutExpired:
            pass


_LIVE: set[_Child] = set()  # every child of this process, kept or running a call
_KEPT: dict[str, _Child] = {}  # name -> the kept child


def kill_all():
    """Kill every child of this process and its process group at once (kept or running), for
    Ctrl-C, SIGTERM and a task's timeout; safe in a signal handler (sends signals only)."""
    for c in list(_LIVE):
        c.kill()
    _KEPT.clear()


def _name(keep) -> str:
    return "engine" if keep is True else str(keep)


def discard(keep=True, kill: bool = False):
    """Shut the long-lived child `keep` down (kill: at once, e.g. after a timeout; a benchmark
    ends its own once it is done with it)."""
    c = _KEPT.pop(_name(keep), None)
    if c is not None:
        c.kill() if kill else c.close()


def _discard_all():
    for name in list(_KEPT):
        discard(name)


# A spawned report worker exits through multiprocessing, whose exit runs these finalizers (and
# the main process's atexit runs them too); a child whose parent was killed ends itself (_watch).
multiprocessing.util.Finalize(None, _discard_all, exitpriority=100)


def _child(keep):
    """(the child to use, whether it is kept): a kept one is shared by the threads of a
    process (a dask worker may have several), one call at a time; a busy one means a fresh."""
    if keep:
        c = _KEPT.get(_name(keep))
        if c is not None and (c.owner != os.getpid() or c.calls >= KEEP_CALLS or c.proc.poll() is not None):
            discard(keep)
            c = None
        if c is None:
            c = _KEPT[_name(keep)] = _Child()
        if c.lock.acquire(blocking=False):
            return c, True
    return _Child(), False


def run_isolated(fn, *args, timeout: float | None = None, keep: bool | str = False):
    """fn(*args) in a child process; returns its value or raises EngineError.

    fn and args must be picklable (a module-level function of an importable module and plain
    data). timeout: seconds (default DEFAULT_TIMEOUT); the child and its process group are
    killed when it runs longer. keep: run in this process's long-lived child of that name
    (True: "engine", the LAMMPS runs, whose library is then loaded once, not once a run;
    "render": the pyvista pictures) instead of a fresh one; fn must then leave no state behind
    (each LAMMPS run opens and closes its own instance). Only a run that succeeded leaves the
    child for the next: an error, a crash, an abort or a timeout ends it and the next call
    starts a new one, so one failing run is still that run's error only and cannot poison the
    runs after it. The environment of each call is this process's at the call.
    """
    timeout = DEFAULT_TIMEOUT if timeout is None else timeout
    c, kept = _child(keep)
    ok = False
    try:
        try:
            out = c.call(fn, args, timeout)
        except Died:
            raise EngineError(f"the engine's process died (crash or abort{c.why()})") from None
        except TimeoutError:
            raise EngineError(f"the engine did not finish within {timeout:g} s (killed)") from None
        if out[0] == "error":  # an engine's failure may poison its process (docs/lammps.md)
            raise EngineError(out[1])
        ok = True
        return out[1]
    finally:
        if kept:
            c.lock.release()
        if not ok:  # also on Ctrl-C: nothing of the call runs on
            c.kill()
            if kept and _KEPT.get(_name(keep)) is c:
                del _KEPT[_name(keep)]
        if not kept or not ok:
            c.close(wait=0 if not ok else 5.0)


# --- in the child -------------------------------------------------------------------------------

def _watch(fd: int):
    """End this child's process group when its parent is gone: the request pipe hangs up (or
    the parent pid changes), also in the middle of a long call."""
    parent, p = os.getppid(), select.poll()
    p.register(fd, 0)  # events 0: only hang-up and errors are reported
    while not p.poll(1000) and os.getppid() == parent:
        pass
    os.killpg(0, signal.SIGKILL)


def _serve(inp, out):
    """The child's loop: read a call, run it, answer, until the input closes."""
    # stdout is the parent's pipe no more: an engine that prints (lifelib's "Compiling...")
    # would break `--json`; its output goes to stderr (the answers travel on the dup'ed pipe)
    os.dup2(2, 1)
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.close(null)
    threading.Thread(target=_watch, args=(inp.fileno(),), daemon=True).start()
    last = dict(os.environ)  # the parent's environment as last seen: what it unsets, this unsets
    while True:
        head = inp.read(_HEAD.size)
        if len(head) < _HEAD.size:
            return
        try:
            fn, args, env = pickle.loads(inp.read(_HEAD.unpack(head)[0]))
            for k in set(last) - set(env):  # what the engine set itself stays
                os.environ.pop(k, None)
            os.environ.update(env)
            last = env
            reply = ("ok", fn(*args))
        except BaseException as e:  # report everything the engine raised, with its type
            reply = ("error", f"{type(e).__name__}: {e}", traceback.format_exc(limit=3))
        sys.stdout.flush()
        try:
            blob = pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception as e:
            blob = pickle.dumps(("error", f"the engine's result cannot be sent back: {type(e).__name__}: {e}", ""))
        out.write(_HEAD.pack(len(blob)) + blob)
        out.flush()
