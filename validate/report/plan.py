"""The report's work as plans and tasks (partival.validate.execute): per case its runs, convergence
levels and stability probes (in parallel), then its pictures from the trajectories those runs
kept; after them, one at a time, the timed work (work-precision points, benchmarks)."""
from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import time
import traceback
from pathlib import Path

from partival.reference.scene import thaw
from .. import cache
from ..execute import Task
from ..results import atomic_write


def case_plan(scene, session, out: Path, quick: bool = False):
    """One case's correctness rows (runs and convergence per engine, stability on the
    reference and the --engine engines: partival.validate.stability.stability_engines; each kind's rows
    as `measure` made them one after another) and its artifacts (returned as a list of
    (title, path) or an error string under the key "artifacts")."""
    from ..convergence import converge_plan
    from ..runner import case_plan as run_plan
    from ..stability import stability_engines, stability_plan
    key = session.key
    runs = [run_plan(scene, e, key=lambda s, e, specs: _run_key(session, s, e, specs)) for e in scene.engines]
    convs = [converge_plan(scene, e, key=key) for e in scene.engines]
    stab_engines = stability_engines(scene)
    stab = [stability_plan(scene, e, key=key) for e in stab_engines]
    got = yield runs + convs + stab
    rows = dict(run=[dict(o.get(), kind="run") for o in got[:len(runs)]],
                convergence=_per_engine("convergence", scene, scene.engines, got[len(runs):len(runs) + len(convs)]),
                stability=_per_engine("stability", scene, stab_engines, got[len(runs) + len(convs):]))
    art = yield [artifact_task(scene, out, session, quick)] if _has_artifacts(scene) else []
    rows["artifacts"] = _place(art[0], out) if art else None
    return rows


def _run_key(session, s, engine, specs):
    from ..runner import compared_with
    partners = sorted(set().union(*[compared_with(e) for e in specs])) if specs else []
    return session.key("run", s, [engine, *partners], [thaw(e) for e in specs], engine=engine)


def _per_engine(kind, scene, engines, outcomes) -> list[dict]:
    """The rows of one kind, engine by engine: one engine's broken scan is its own error row
    and leaves the other engines' rows."""
    return [r for e, o in zip(engines, outcomes) for r in _kind(kind, scene, [o], engine=e)]


def _kind(kind, scene, outcomes, engine=None) -> list[dict]:
    """The rows of one kind of measurement, or one error row when any of them raised (as
    when they ran one after another: the first error in order ends the kind)."""
    try:
        return [dict(r, kind=kind) for o in outcomes for r in o.get()]
    except Exception as e:  # a broken measurement is reported, the report goes on
        return [dict(kind=kind, case=scene.id, engine=engine, status="error", passed=False,
                     message=f"{type(e).__name__}: {e}", reason=f"{type(e).__name__}: {e}",
                     traceback=getattr(e, "remote_traceback", "") or traceback.format_exc(limit=4))]


def single(task):
    """A plan of one task: its result dict."""
    res = yield [task]
    return res[0]


def timing_plan(scene, session):
    """The case's work-precision rows: one task per point, run in the timing phase."""
    from ..workprecision import workprecision_plan
    got = yield [workprecision_plan(scene, key=session.key)]
    return _kind("workprecision", scene, got)


# --- artifacts -----------------------------------------------------------------------------

def _has_artifacts(scene) -> bool:
    from ..artifacts import ARTIFACTS
    return ARTIFACTS.load().get(scene.method) is not None


def make_artifacts(scene, quick: bool = False) -> dict:
    """Run the method's artifact function (a task) in a scratch folder, in the report's mode
    (quick: the studies a picture runs of its own take their short sizes, even for a case
    without a [quick] table); returns the items as paths relative to the report folder and
    every file it wrote, as bytes (a worker may be on another machine)."""
    from ..artifacts import ARTIFACTS
    fn = ARTIFACTS.load()[scene.method]
    base = Path(tempfile.mkdtemp(prefix="partival-art-"))
    try:
        items = fn(scene, base / "artifacts" / scene.id, quick)
        items = [(title, str(Path(p).resolve().relative_to(base.resolve()))) for title, p in items]
        files = {str(p.relative_to(base)): p.read_bytes() for p in sorted(base.rglob("*"))
                 if p.is_file() and not p.name.startswith(".")}
        return dict(items=items, files=files)
    finally:
        shutil.rmtree(base, ignore_errors=True)


def artifact_task(scene, out: Path, session, quick: bool = False) -> Task:
    from ..artifacts import ARTIFACTS
    fn = ARTIFACTS.load()[scene.method]
    seeds = (fn.__module__,)
    key = None
    if session.cache is not None:
        key = cache.digest(dict(v=cache.VERSION, what="artifact", scene=thaw(scene.raw), id=scene.id, quick=quick,
                                code=cache.code_hash(seeds),
                                engines=[cache.engine_identity(e, scene) for e in scene.engines],
                                data=cache.data_hash(), np=os.environ.get("PARTIVAL_LAMMPS_NP", "1")))
    return Task(make_artifacts, (scene, quick), key=key, label=f"{scene.id} artifacts",
                accept=lambda res: _present(res, out), shrink=_manifest)


def _manifest(value: dict) -> dict:
    """What the store keeps of an artifact result: the items and each file's size and hash
    (the files themselves stay in the report folder)."""
    return dict(items=value["items"], files={k: [len(v), hashlib.sha256(v).hexdigest()]
                                              for k, v in value["files"].items()})


def _present(res, out: Path) -> bool:
    """A stored artifact result is usable when its files are still in the report folder."""
    if not res["ok"]:
        return True
    for rel, (size, sha) in res["value"]["files"].items():
        p = Path(out) / rel
        if not p.is_file() or p.stat().st_size != size:
            return False
    return True


def _place(res, out: Path):
    """Write a fresh artifact result's files into the report folder; the items as paths."""
    if not res["ok"]:
        return f"{res['error']['type']}: {res['error']['message']}"
    v = res["value"]
    if v["files"] and isinstance(next(iter(v["files"].values())), (bytes, bytearray)):
        try:
            for rel, data in v["files"].items():
                atomic_write(Path(out) / rel, data)
        except OSError as e:  # a full report folder: the case's rows stand, its page says so
            return f"{e.filename}: {e.strerror}"
    return [(title, Path(out) / rel) for title, rel in v["items"]]


# --- benchmarks ------------------------------------------------------------------------------

def bench_task_fn(name: str, quick: bool) -> dict:
    from ..benchmarks import run_benchmarks
    from ..env import machine
    t0 = time.perf_counter()
    row = run_benchmarks([name], quick)[0]
    return dict(row, bench_s=time.perf_counter() - t0, measured_on=machine())


def bench_task(name: str, quick: bool, session) -> Task:
    from ..benchmarks import BENCHMARKS
    from ..env import environment, machine
    key = None
    if session.cache is not None:
        fn = BENCHMARKS.get_fn(name)
        key = cache.digest(dict(v=cache.VERSION, what="bench", name=name, quick=quick,
                                code=cache.code_hash((fn.__module__,)), data=cache.data_hash(),
                                packages=environment()["packages"], machine=machine(), np=session.np))
    return Task(bench_task_fn, (name, quick), key=key, label=f"bench {name}")


def warm_bench(name: str) -> None:
    from ..benchmarks import BENCHMARKS
    BENCHMARKS.get_fn(name).warm()


def warm_task(name: str) -> Task:
    """The benchmark's build (compilation), untimed, in the parallel phase (never stored: what it
    leaves is numba's disk cache). One group: the benchmarks share kernels (automata times the
    lattice gases too), which the first to finish leaves compiled for the others."""
    return Task(warm_bench, (name,), label=f"bench {name} (compile)", group="benchmark compilation")
