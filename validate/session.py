"""What the tasks of one command share: the executor, the content-addressed store, the keys,
the environment every task runs in (MPI ranks for LAMMPS, the trajectory store)."""
from __future__ import annotations

import os
import time
from pathlib import Path

from partival.reference.schema import SceneError
from . import cache
from .execute import Local, drive, make_pool


def _cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def _count_from_env(name: str, default: int) -> int:
    text = os.environ.get(name, "")
    if text:
        try:
            if int(text) >= 1:
                return int(text)
        except ValueError:
            pass
        raise SceneError(name, "", f"expected a positive whole number, got {text!r}")
    return default


def rank_budget() -> int:
    """The most MPI ranks one run may start: PARTIVAL_MAX_RANKS, else the cores this process may
    run on (ranks beyond them only wait for one another, and thousands exhaust the machine)."""
    return _count_from_env("PARTIVAL_MAX_RANKS", _cores())


def job_budget() -> int:
    """The most worker processes (-j) a command may start: PARTIVAL_MAX_JOBS, else four a core
    (workers beyond the cores only share them; a thousand exhaust the machine's processes)."""
    return _count_from_env("PARTIVAL_MAX_JOBS", 4 * _cores())


class Session:
    """jobs, scheduler: where tasks run (partival.validate.execute.make_pool); timeout: one task's
    wall-clock limit, s (None: none); store: the results store (partival.validate.results.Store) whose
    cache/ folder answers tasks when reuse (force: answer nothing, store everything);
    np: MPI ranks of the LAMMPS engine; trajectories: keep the runs' trajectories for the
    pictures (under the store's trajectories/)."""

    def __init__(self, jobs=1, scheduler=None, timeout=None, store=None, reuse=False, force=False,
                 np=1, trajectories=False):
        if np > rank_budget():  # before anything starts
            raise SceneError("--np", "", f"{np} MPI ranks exceed the budget of {rank_budget()} (the cores "
                             "this process may use; PARTIVAL_MAX_RANKS sets another)")
        if jobs > job_budget():
            raise SceneError("-j", "", f"{jobs} worker processes exceed the budget of {job_budget()} (four a "
                             "core this process may use; PARTIVAL_MAX_JOBS sets another)")
        self.timeout, self.np = timeout, np
        self.env = {"PARTIVAL_LAMMPS_NP": str(np)}
        os.environ["PARTIVAL_LAMMPS_NP"] = str(np)  # pre-flight and supports() run here
        self.cache = None
        if store is not None and (reuse or force):
            from .env import git_revision
            self.cache = cache.Cache(Path(store.root) / "cache", git_revision(), force)
        self.traj_dir = Path(store.root) / "trajectories" if (store is not None and trajectories) else None
        if force and self.traj_dir is not None:  # kept runs answer only if this run made them
            self.env["PARTIVAL_TRAJECTORIES_SINCE"] = repr(time.time())
        self.pool = make_pool(jobs, scheduler, isolate=timeout is not None)
        self._timed_pool = None
        self.tasks = 0

    @property
    def kind(self) -> str:
        return self.pool.kind

    def key(self, kind, scene, engines, spec, **params):
        """A task's content key (partival.validate.cache.unit_key), None when nothing is stored."""
        if self.cache is None:
            return None
        return cache.unit_key(kind, scene, engines, spec, np=self.np, **params)

    def drive(self, plans, timing=False, **kw):
        """Run plans (partival.validate.execute.drive) with this session's pool, store and environment;
        timing: one task at a time (the other workers idle)."""
        env = dict(self.env)
        if self.traj_dir is not None:
            env["PARTIVAL_TRAJECTORIES"] = str(self.traj_dir)
        pool = self._timed() if timing else self.pool
        return drive(plans, pool, self.cache, self.timeout, 1 if timing else None, env=env, **kw)

    def _timed(self):
        """The pool of the one-at-a-time work: a worker process of its own where the local pool has
        several. A process pool hands each task to whichever idle worker takes it first, and the
        report's timed points went to its two workers in strict turns, so every work-precision
        series paid its warm-up (a whole run of its cheapest point) in both; one process warms each
        series once. Its first task pays the imports (~1 s), as a fresh worker's does."""
        if not isinstance(self.pool, Local) or self.pool.workers < 2:
            return self.pool
        if self._timed_pool is None:
            self._timed_pool = Local(1)
        return self._timed_pool

    def close(self):
        self.pool.shutdown()
        if self._timed_pool is not None:
            self._timed_pool.shutdown()
        if self.traj_dir is not None:
            cache.prune_trajectories(self.traj_dir)

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        if exc is None:
            self.close()
        else:
            self.pool.kill()
            if self._timed_pool is not None:
                self._timed_pool.kill()
