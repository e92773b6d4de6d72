"""`partival report`: run every case's measurements, store them, write the HTML report.

Layout under --out (default reports/ beside validate/: cases.ROOT, not the current directory): index.html (case x engine matrix), cases/<id>.html
(checks, convergence, work-precision, stability, each with its figure), figures/*.png,
tables/*.csv (pandas). Every file is written atomically; index.html last.
"""
from __future__ import annotations

import html
import json
import multiprocessing
import sys
import time
from dataclasses import replace
from functools import partial
from pathlib import Path

import pandas as pd

from partival.reference.schema import SceneError
from .. import cases, interrupt, progress
from ..benchmarks import shown_columns
from ..paths import ROOT, WORK
from ..interrupt import held
from ..results import Store, atomic_write
from ..cli import finite
from . import figures
from ..env import environment

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,sans-serif;margin:2rem auto;max-width:1100px;
padding:0 1rem;color:#1d232a;line-height:1.45}
h1{font-size:1.6rem}h2{font-size:1.2rem;margin-top:2rem;border-bottom:1px solid #dde}
table{border-collapse:collapse;margin:.6rem 0;font-size:.88rem}
th,td{border:1px solid #d5d9e0;padding:.25rem .55rem;text-align:left;vertical-align:top}
th{background:#f2f4f8}td.num{text-align:right;font-variant-numeric:tabular-nums}
.pass{background:#d9f2dc;color:#14532d;font-weight:600}.fail{background:#fbd9d9;color:#7f1d1d;font-weight:600}
.error{background:#fde8c8;color:#7c2d12;font-weight:600}.na{background:#e8e8ec;color:#444}
img{max-width:100%;border:1px solid #e3e6ec;margin:.4rem 0}
footer{margin-top:3rem;font-size:.78rem;color:#555;border-top:1px solid #dde;padding-top:.6rem}
pre{background:#f6f7f9;padding:.6rem;overflow-x:auto;font-size:.8rem}
.note{color:#555;font-size:.85rem}.wide{overflow-x:auto}
"""


def _cls(status):
    return {"pass": "pass", "fail": "fail", "error": "error", "n/a": "na"}.get(status, "")


def _fmt(x):
    if isinstance(x, float):
        return "" if x != x else f"{x:.4g}"  # NaN: a column this row does not have
    return "" if x is None else html.escape(str(x))


def _table(df: pd.DataFrame, status_col=None) -> str:
    out = ["<div class='wide'><table><tr>" + "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns) + "</tr>"]
    for _, r in df.iterrows():
        cells = []
        for c in df.columns:
            v = r[c]
            cls = _cls(v) if c == status_col else ("num" if isinstance(v, (int, float)) else "")
            cells.append(f'<td class="{cls}">{_fmt(v)}</td>')
        out.append("<tr>" + "".join(cells) + "</tr>")
    return "\n".join(out + ["</table></div>"])


def measure(scene, progress=None) -> list[dict]:
    """Every measurement of one case, one row each, each row with its `kind` (run here, one
    after another)."""
    from ..execute import Inline, drive
    from ..runner import case_plan as run_plan
    from ..convergence import converge_plan
    from ..stability import stability_engines, stability_plan
    from ..workprecision import workprecision_plan
    from .plan import _kind, _per_engine
    rows = [dict(o.get(), kind="run") for o in drive([run_plan(scene, e) for e in scene.engines], Inline())]
    rows += _per_engine("convergence", scene, scene.engines,
                        drive([converge_plan(scene, e) for e in scene.engines], Inline()))
    rows += _kind("workprecision", scene, drive([workprecision_plan(scene)], Inline()))
    stab = stability_engines(scene)
    rows += _per_engine("stability", scene, stab, drive([stability_plan(scene, e) for e in stab], Inline()))
    return rows


TIMING_NOTES = {
    "alone": ("Work-precision points and benchmarks were timed one at a time after the parallel "
              "correctness phase, on one worker while the others stood idle; checks, convergence "
              "levels and stability probes ran in parallel ({kind})."),
    "beside": ("Work-precision points and one-core benchmarks were timed one at a time on a worker kept "
               "for them while the other workers ran the checks, convergence levels and stability probes "
               "({kind}; the cores share the memory bus and caches, see docs/scale.md for what that "
               "changes); benchmarks on several cores ran last, with every other worker idle."),
}


def timing_note(env) -> str:
    return TIMING_NOTES[env.get("timing", "alone")].format(kind=env.get("executor", "serial"))


def build(out=None, quick=False, only=None, store: Store | None = None, jobs: int = 1,
          scheduler: str | None = None, timeout: float | None = None, force: bool = False,
          np: int = 1, reuse: bool = True, timing: str = "alone", engines=(), junit=None,
          as_json: bool = False) -> int:
    """Run every case's measurements and write the report. jobs/scheduler: where the tasks run
    (partival.validate.execute); reuse: answer unchanged units from the store (force: run all again);
    np: MPI ranks of the LAMMPS runs; timeout: one task's wall-clock limit, s; timing: 'alone'
    (the timed work after the parallel phase, the other workers idle) or 'beside' (one worker
    kept for the timed work while the others run the checks; benchmarks on several cores still
    alone, at the end). engines: engines (--engine) added to every case, run where the case
    does not exclude them and their supports() accepts it, n/a with the reason elsewhere;
    junit: a JUnit XML file of every check (partival.validate.junit); as_json: print the case x engine
    matrix, one JSON object per cell."""
    from ..session import Session
    out = Path(out or WORK / "reports")
    store = store or Store()
    ids = _selected(only) if only else cases.discover()
    t_start = time.perf_counter()
    scenes, done, timed = {}, {}, {}
    for cid, path in ids.items():
        try:
            scenes[cid] = _with_engines(cases.load(str(path), quick=quick), engines)
        except SceneError as e:
            done[cid] = dict(run=[dict(kind="run", case=cid, engine=None, status="error", checks=[],
                                       metrics={}, wall_s=0.0, error=str(e), reason=str(e), bad_input=True)],
                             convergence=[], stability=[], artifacts=None)
    if only:  # the cases named with --case: every file and run vetted before any runs, as `run`
        from ..runner import refusals
        refused = [d["run"][0] for d in done.values()] + refusals(
            [(s, e) for s in scenes.values() for e in s.engines])
        if refused:
            print("\n".join(f"partival: {r['error']}" for r in refused), file=sys.stderr)
            if junit:
                from ..junit import write
                write(junit, [dict(r, kind="run") for r in refused], "partival report")
            return 2
    bench, names = [], ([] if only else _bench_names())
    with Session(jobs, scheduler, timeout, store, reuse=reuse, force=force, np=np,
                 trajectories=True) as session:
        from . import cost as cost_pages  # timed one at a time too, cached like the rest
        cost_rows = []
        later = _timing(session, scenes, timed, names, quick, bench)
        # the benchmarks' compilation (later[0]) before the cases: last, its longest task (the
        # lattice gases' threaded and blocked sweeps, ~50 s of one worker) was the parallel phase's tail
        phases = later[:1] + [_correctness(session, ids, scenes, done, out, quick)] + later[1:]
        if not only:
            phases.insert(2, cost_pages.judge_phase(quick, session))  # untimed: in the parallel part
            phases.append(cost_pages.phase(quick, store, session, cost_rows))
        finished = False
        try:
            run_phases(session, phases, beside=timing == "beside")
            if not only:
                cost_rows = cost_pages.finish(cost_rows, quick, store)
            finished = True
        finally:  # also on Ctrl-C or SIGTERM: every finished row is kept
            with held():
                all_rows = _ordered(ids, done, timed) + [dict(b, kind="bench") for b in bench]
                all_rows += cost_rows if finished else []
                run_id = store.record(all_rows, ("report --quick" if quick else "report") if finished
                                      else "report (interrupted)")
        kind = session.kind
        hits = (session.cache.hits, session.cache.ran) if session.cache else None
    env = dict(environment(), executor=kind, timing=timing if jobs > 1 or scheduler else "alone")
    t_pages = time.perf_counter()
    _DRAWS.update(defer=True, todo=[])
    try:
        if cost_rows:
            cost_pages.write(out, cost_rows, store, env, quick)
        if bench:
            _bench_page(out, bench, env, quick)
        for cid, scene in scenes.items():
            rows = [r for r in all_rows if r.get("case") == cid]
            _case_page(out, scene, rows, store, run_id, env, quick, done[cid]["artifacts"])
    finally:
        _DRAWS["defer"] = False
    drawn = _draw_figures(max(jobs, 1))
    from .matrix import matrix
    cells = matrix(ids, all_rows, scenes, engines)
    atomic_write(out / "matrix.json", json.dumps([finite(c) for c in cells], indent=1, allow_nan=False))
    _index(out, ids, all_rows, scenes, store, run_id, env, quick, bool(cost_rows), engines)
    if junit:
        from ..junit import write
        write(junit, all_rows, "partival report")
    if as_json:
        for c in cells:
            print(json.dumps(finite(dict(c, kind="matrix")), allow_nan=False), flush=True)
    _say(f"[phase] pages and {drawn} figures: {time.perf_counter() - t_pages:.1f} s")
    failed = [r for r in all_rows if r.get("status", "pass") in ("fail", "error") or r.get("passed") is False]
    if failed:
        print("failing: " + ", ".join(sorted({f"{r.get('case') or r.get('name')} ({r['kind']})" for r in failed})),
              file=sys.stderr)
    reused = "" if hits is None else f"; {hits[0]} tasks answered from the store, {hits[1]} run"
    print(f"report: {out / 'index.html'} ({len(ids)} cases, {len(failed)} failing rows; "
          f"{time.perf_counter() - t_start:.1f} s on {kind}{reused})", file=sys.stderr)
    return 0 if not failed else 1


def _selected(only) -> dict:
    """The cases --case names (ids, TOML paths, globs of either: partival.validate.cases.expand) as
    id -> path, in the order given."""
    known, out = cases.discover(), {}
    for ref in cases.expand(only, "--case"):
        if ref in known:
            out[ref] = known[ref]
            continue
        path = cases.resolve(ref, "--case")
        cid = cases.load(str(path)).id
        if cid in out and Path(out[cid]).resolve() != Path(path).resolve():
            raise SceneError(path, "case.id", f"the case id {cid!r} is also {out[cid]}'s: two cases of one "
                             "id cannot be told apart in the results")
        out[cid] = path
    return out


def _with_engines(scene, engines):
    """The scene with the --engine engines beside its own (each once)."""
    if not engines:
        return scene
    return replace(scene, engines=tuple(dict.fromkeys([*scene.engines, *engines])))


def _ordered(ids, done, timed) -> list[dict]:
    """The rows in the order of a run one after another: per case its runs, convergence,
    work-precision, stability."""
    rows = []
    for cid in ids:
        if cid in done:
            d = done[cid]
            rows += d["run"] + d["convergence"] + timed.get(cid, []) + d["stability"]
    return rows


_BAR = {"bar": None}  # the progress bar of the phases now running (lines are written above it)


def _say(line):
    bar = _BAR["bar"]
    if bar is not None and not bar.disable:
        bar.write(line)
    else:
        print(line, file=sys.stderr, flush=True)


class Phase:
    """Plans with their on_done(i, outcome); lane 1: timed (one task at a time); alone: run
    with every other worker idle (a benchmark on several cores)."""

    def __init__(self, plans, on_done, lane=0, alone=False):
        self.plans, self.on_done, self.lane, self.alone = plans, on_done, lane, alone


def run_phases(session, phases, beside: bool):
    """beside (and two workers or more): the ordinary phases and the timed ones together, the
    timed tasks one at a time on a worker kept for them (partival.validate.execute lanes); then the
    phases that run alone. Otherwise one phase after another, the timed ones one task at a time
    with the other workers idle."""
    if beside and session.pool.workers >= 2:
        groups = [[p for p in phases if not p.alone], [p for p in phases if p.alone]]
    else:
        groups = [[p for p in phases if p.lane == 0], [p for p in phases if p.lane == 1]]
    for group in groups:
        group = [p for p in group if p.plans]
        if not group:
            continue
        plans, lanes, owner = [], [], []
        for p in group:
            plans += p.plans
            lanes += [p.lane] * len(p.plans)
            owner += [(p, i) for i in range(len(p.plans))]
        timed = all(p.lane == 1 for p in group)
        desc = ("timed runs (one at a time)" if timed else "checks, studies, pictures"
                + ("; timed runs beside" if any(p.lane for p in group) else ""))
        bar = progress.bar(desc)
        _BAR["bar"] = bar
        t0 = time.perf_counter()

        def new(task):
            bar.total += 1
            bar.refresh()

        def done(k, outcome):
            p, i = owner[k]
            p.on_done(i, outcome)

        ran = [0]

        def task_done(task, res):
            ran[0] += 1
            bar.update(1)

        try:
            session.drive(plans, timing=timed, on_done=done, on_new=new,
                          on_task=task_done, lanes=None if timed else lanes)
        finally:
            bar.close()
            _BAR["bar"] = None
        _say(f"[phase] {desc}: {ran[0]} tasks in {time.perf_counter() - t0:.1f} s")


def _correctness(session, ids, scenes, done, out, quick=False) -> Phase:
    """Every case's runs, convergence levels, stability probes, then its pictures (in
    parallel). One line per case as it finishes."""
    from .plan import case_plan
    order = [cid for cid in ids if cid in scenes]
    t0 = time.perf_counter()
    count = {"n": len(done)}

    def finished(i, outcome):
        cid = order[i]
        if outcome.error is not None:  # a bug in planning: this case's error, not the report's
            e = outcome.error
            outcome.value = dict(run=[dict(kind="run", case=cid, engine=None, status="error", checks=[],
                                           metrics={}, wall_s=0.0, error=f"{type(e).__name__}: {e}",
                                           reason=f"{type(e).__name__}: {e}")],
                                 convergence=[], stability=[], artifacts=None)
        done[cid] = outcome.value
        count["n"] += 1
        rows = [r for k in ("run", "convergence", "stability") for r in done[cid][k]]
        runs = done[cid]["run"]
        ok = runs and all(r["status"] in ("pass", "n/a") for r in runs) and all(
            r.get("passed", True) for r in rows if r["kind"] != "run")
        reused = all(r.get("reused") for r in rows if "reused" in r) and any("reused" in r for r in rows)
        _say(f"[{count['n']}/{len(ids)}] {cid}: {'pass' if ok else 'FAIL'} "
             f"(at {time.perf_counter() - t0:.1f} s{', from the store' if reused else ''})")

    return Phase([case_plan(scenes[cid], session, out, quick) for cid in order], finished)


def _bench_names():
    from ..benchmarks import BENCHMARKS
    return sorted(BENCHMARKS.load())


def _timing(session, scenes, timed, names, quick, bench) -> list[Phase]:
    """The timed work, one task at a time: work-precision points and the one-core benchmarks
    (lane 1), then each benchmark that uses several cores (alone)."""
    from ..benchmarks import BENCHMARKS
    from .plan import bench_task, single, timing_plan, warm_task
    wp = [cid for cid, s in scenes.items() if s.workprecision]

    def put(i, outcome):
        timed[wp[i]] = outcome.get()

    def bench_done(name):
        def finished(_, outcome):
            res = outcome.get()
            row = res["value"] if res["ok"] else dict(
                name=name, title=name, status="error", columns=[], rows=[], notes=[], quick=quick,
                error=f"{res['error']['type']}: {res['error']['message']}")
            for k in ("reused", "revision", "computed_at"):
                if k in res:
                    row[k] = res[k]
            bench.append(row)
            took = "from the store" if res.get("reused") else f"{res.get('wall_s', 0.0):.1f} s"
            _say(f"[bench] {name}: {row['status']} ({took})")
        return finished

    alone = {n for n in names if getattr(BENCHMARKS.get_fn(n), "alone", False)}
    # untimed, beside the checks: the full benchmarks' compilation (a failure there shows again,
    # and is reported, when the benchmark runs; a quick benchmark runs fewer kernels than it builds)
    tasks = {n: bench_task(n, quick, session) for n in names}
    warm = [] if quick else [n for n in names if getattr(BENCHMARKS.get_fn(n), "warm", None)
                             and _will_run(tasks[n], session)]
    phases = [Phase([single(warm_task(n)) for n in warm], lambda i, outcome: None)]
    phases += [Phase([timing_plan(scenes[cid], session) for cid in wp], put, lane=1)]
    phases += [Phase([single(tasks[n])], bench_done(n), lane=1, alone=n in alone) for n in names]
    return phases


def _will_run(task, session) -> bool:
    """Whether the store will not answer the task (so that its preparation is worth doing)."""
    c = session.cache
    return c is None or not task.key or c.force or c.get(task.key) is None


def _bench_page(out, bench, env, quick):
    body = ["<p><a href='index.html'>&larr; all cases</a></p><h1>Benchmarks</h1>",
            "<p>Throughput measured in one run on this machine (medians of repeats); ratios "
            "compare engines measured side by side, each key naming its direction: A_over_B is A's "
            "throughput over B's, reference_over_this the reference's over the row's engine (above 1: "
            "the reference is faster). Not timed tests.</p>",
            f"<p class='note'>{html.escape(timing_note(env))}</p>"]
    for b in bench:
        body.append(f"<h2 id='{html.escape(b['name'])}'>{html.escape(b['title'])}</h2>")
        if _source(b):
            body.append(f"<p class='note'>{html.escape(_source(b))}</p>")
        if b.get("error"):
            body.append(f"<p class='error'>error: {html.escape(b['error'])}</p>")
        if b["rows"]:
            df = pd.DataFrame(b["rows"], columns=b["columns"])
            _csv(out, f"bench-{b['name']}", df)
            if b.get("plot"):
                png = out / "figures" / f"bench-{b['name']}.png"
                _figure(partial(figures.bench_plot, b, png), png, "bench", b)
                body.append(f"<img src='figures/{png.name}' alt='{html.escape(b['title'])}'>")
            body.append(_table(df[shown_columns(b["columns"])]))  # the CSV keeps the old keys too
        body += [f"<p class='note'>{html.escape(n)}</p>" for n in b["notes"]]
    atomic_write(out / "benchmarks.html", _page("partival benchmarks", "\n".join(body), env, quick))


def _footer(env, quick) -> str:
    pk = ", ".join(f"{k} {v}" for k, v in env["packages"].items())
    return (f"<footer>partival revision {env['revision']} &middot; {env['date']} &middot; "
            f"{'quick mode' if quick else 'full mode'}<br>Python {env['python']}; {pk}<br>"
            f"CPU: {html.escape(env['cpu'])}, {env['cores']} cores; {html.escape(env['platform'])}"
            + (f"<br>ran on: {html.escape(env['executor'])}" if env.get("executor") else "") + "</footer>")


def _page(title, body, env, quick, depth=0) -> str:
    return (f"<!doctype html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<meta name='viewport' content='width=device-width,initial-scale=1'><style>{CSS}</style></head>"
            f"<body>{body}{_footer(env, quick)}</body></html>")


def _primary_error(run_row):
    checks = run_row.get("checks")
    first = checks[0] if isinstance(checks, list) and checks else None
    return first.get("error") if isinstance(first, dict) else None


def _num(x, spec):
    """A number formatted, or None where a row holds none (null, or a foreign value in the store)."""
    return format(x, spec) if isinstance(x, (int, float)) and not isinstance(x, bool) else None


def _change(store, row, run_id):
    prev = store.previous(row, run_id)
    if prev is None:
        return "first run"
    if row["kind"] == "run":
        a, b = _num(_primary_error(prev), ".3g"), _num(_primary_error(row), ".3g")
        same = prev.get("status") == row.get("status")
        delta = "" if a is None or b is None else f"; error {a} -> {b}"
        return ("unchanged" if same else f"{prev.get('status')} -> {row.get('status')}") + delta
    if row["kind"] == "convergence":
        a, b = _num(prev.get("observed_order"), ".3f"), _num(row.get("observed_order"), ".3f")
        return f"order {a or 'n/a'} -> {b or 'n/a'}"
    a, b = _num(prev.get("measured"), ".6g"), _num(row.get("measured"), ".6g")
    if row["kind"] == "stability" and a and b:
        return f"boundary {a} -> {b}"
    return ""


_DRAWS = {"defer": False, "todo": []}  # figures whose drawing waits for _draw_figures


def _figure(draw, png: Path, *what, code=("partival.validate.report.figures",)):
    """draw() a figure unless the same one (drawn from the same rows by the same code: the
    modules `code`) is already there: a key file beside the PNG names what it was drawn from.
    While the pages are written the drawing is deferred (_draw_figures draws them in parallel);
    draw must then hold its own arguments (functools.partial, not a lambda over a loop)."""
    from .. import cache
    key = cache.digest(dict(what=_drawn_from(what), code=cache.code_hash(tuple(code))))
    mark = png.with_name(f".{png.name}.key")
    if png.is_file() and mark.is_file() and mark.read_text() == key:
        return
    if _DRAWS["defer"]:
        _DRAWS["todo"].append((draw, png, mark, key))
        return
    draw()
    atomic_write(mark, key)


PROVENANCE = ("reused", "revision", "computed_at", "from_store")  # where a row came from, not what it says


def _drawn_from(obj):
    """What a figure shows: its rows less their provenance (a row reused from the store draws
    the same figure as the run that made it)."""
    if isinstance(obj, dict):
        return {k: _drawn_from(v) for k, v in obj.items() if k not in PROVENANCE}
    if isinstance(obj, (list, tuple)):
        return [_drawn_from(v) for v in obj]
    return obj


def _draw_one(i: int):
    """Draw deferred figure i (in a forked child, which inherits the list): None, or the error
    and, for a file that could not be written, its (errno, strerror, filename)."""
    try:
        _DRAWS["todo"][i][0]()
        return None
    except OSError as e:  # the report folder is full: the others are drawn, then the report fails
        return f"{type(e).__name__}: {e}", (e.errno, e.strerror, e.filename)
    except Exception as e:  # one broken figure is reported; the others are drawn
        return f"{type(e).__name__}: {e}", None


def _draw_figures(jobs: int) -> int:
    """Draw the deferred figures, in `jobs` forked processes when there are several (matplotlib
    is single-threaded, and the figures of a full report took about 45 s one after another);
    a figure's key file is written once it is drawn. Returns the number drawn."""
    todo = _DRAWS["todo"]
    n = len(todo)
    if jobs > 1 and n > 1 and "fork" in multiprocessing.get_all_start_methods():
        # the workers' signals as every worker's (interrupt.worker): forked, they would keep the main
        # process's SIGTERM handler. They start with SIGINT and SIGTERM blocked (interrupt.deferred:
        # none lands before the initializer has set what they do) and, once the figures are drawn,
        # end on the pool's sentinels (close, join), not by SIGTERM: `with Pool` terminates, and a
        # worker still starting when the figures were drawn got that SIGTERM before its initializer,
        # under a handler it was forked with that did not end it, then waited on the task queue's
        # lock for ever, the report with it (a fresh-clone make test hung in test_report on
        # 2026-12-25; tests/test_report.py reproduces it with a handler that only notes SIGTERM).
        with interrupt.deferred():
            pool = multiprocessing.get_context("fork").Pool(min(jobs, n), initializer=interrupt.worker)
        try:
            errors = pool.map(_draw_one, range(n), chunksize=1)
            pool.close()
        except BaseException:
            pool.terminate()
            raise
        finally:
            pool.join()
    else:
        errors = [_draw_one(i) for i in range(n)]
    for (_, png, mark, key), err in zip(todo, errors):
        if err is None:
            atomic_write(mark, key)
        else:
            _say(f"figure {png.name} failed: {err[0]}")
    todo.clear()
    unwritten = [err[1] for err in errors if err and err[1]]
    if unwritten:
        raise OSError(*unwritten[0])
    return n


def _source(r) -> str:
    """Run now, or reused from the store (and from which revision)."""
    if "reused" not in r:
        return ""
    rev = r["revision"] if isinstance(r["revision"], str) else ", ".join(r["revision"])
    if r["reused"]:
        return f"reused from the store (revision {rev}, computed {r['computed_at']})"
    return f"run now (revision {rev})"


def _case_page(out, scene, rows, store, run_id, env, quick, artifacts=None):
    cid = scene.id
    body = [f"<p><a href='../index.html'>&larr; all cases</a></p><h1>{html.escape(scene.title)}</h1>",
            f"<p><code>{cid}</code> &middot; method <code>{scene.method}</code> &middot; "
            f"<code>{html.escape(str(Path(scene.path).relative_to(ROOT) if Path(scene.path).is_relative_to(ROOT) else scene.path))}</code></p>",
            f"<p>{html.escape(scene.description)}</p>"]
    runs = [r for r in rows if r["kind"] == "run"]
    body.append("<h2>Checks</h2>")
    for r in runs:
        body.append(f"<p>Engine <b>{r['engine']}</b>: <span class='{_cls(r['status'])}'>&nbsp;{r['status']}&nbsp;</span> "
                    f"in {r['wall_s']:.2f} s &middot; change since the previous run: {_change(store, r, run_id)}"
                    + (f" &middot; {html.escape(_source(r))}" if _source(r) else "") + "</p>")
        if r.get("error"):
            body.append(f"<p class='note'>error: {html.escape(r['error'])}</p>")
        if r.get("checks"):
            df = pd.DataFrame(r["checks"])
            df["passed"] = df["passed"].map({True: "pass", False: "fail"})
            _csv(out, f"{cid}-{r['engine']}-checks", df)
            body.append(_table(df[["quantity", "observed", "comparison", "expected", "error", "tolerance",
                                   "passed", "source"]], "passed"))
        for note in r.get("notes", []):
            body.append(f"<p class='note'>note: {html.escape(note)}</p>")
    for kind, title, fig in (("convergence", "Convergence", figures.convergence),
                             ("workprecision", "Work-precision: what accuracy costs in time", figures.workprecision),
                             ("stability", "Stability: measured boundary against theory", figures.stability)):
        krows = [r for r in rows if r["kind"] == kind]
        if not krows:
            continue
        body.append(f"<h2>{title}</h2>")
        for r in krows:
            if r.get("status") == "error":
                body.append(f"<p class='error'>error: {html.escape(r['message'])}</p>")
            elif r.get("status") == "n/a":
                body.append(f"<p class='note'>{html.escape(str(r['engine']))}: n/a &mdash; {html.escape(r['reason'])}</p>")
        good = [r for r in krows if r.get("status") not in ("error", "n/a")]
        if not good:
            continue
        png = out / "figures" / f"{cid}-{kind}.png"
        _figure(partial(fig, good, png, scene.title), png, kind, good, scene.title)
        body.append(f"<img src='../figures/{png.name}' alt='{kind} figure for {cid}'>")
        df = _kind_table(kind, good, store, run_id)
        _csv(out, f"{cid}-{kind}", df)
        body.append(_table(df, "result"))
    if [r for r in rows if r["kind"] == "workprecision" and "median_s" in r]:
        body.append(f"<p class='note'>{html.escape(timing_note(env))}</p>")
    body += _artifacts(out, scene, artifacts)
    body.append(f"<h2>Scene file</h2><details><summary>{html.escape(Path(scene.path).name)}</summary>"
                f"<pre>{html.escape(Path(scene.path).read_text())}</pre></details>")
    atomic_write(out / "cases" / f"{cid}.html", _page(scene.title, "\n".join(body), env, quick))


def _artifacts(out, scene, items) -> list[str]:
    """The pictures and files of the case (made by its artifact task from the checks' runs):
    a list of (title, path), or the error string of a failed artifact task."""
    if items is None:
        return []
    body = ["<h2>Pictures and files</h2>"]
    if isinstance(items, str):  # a broken picture is reported, the report goes on
        return body + [f"<p class='error'>artifacts failed: {html.escape(items)}</p>"]
    for title, path in items:
        rel = Path(path).resolve().relative_to(out.resolve())
        if Path(path).suffix.lower() in (".png", ".svg", ".jpg"):
            body.append(f"<figure><img src='../{rel}' alt='{html.escape(title)}'>"
                        f"<figcaption>{html.escape(title)}</figcaption></figure>")
        else:
            body.append(f"<p><a href='../{rel}'>{html.escape(title)}</a></p>")
    return body


def _kind_table(kind, rows, store, run_id) -> pd.DataFrame:
    ok = lambda r: "pass" if r.get("passed", True) else "fail"  # noqa: E731
    if kind == "convergence":
        return pd.DataFrame([dict(engine=r["engine"], study=r["name"], parameter=r["parameter"],
                                  values=", ".join(f"{v:g}" for v in r["values"]),
                                  errors=", ".join(f"{e:.3e}" for e in r["errors"]),
                                  observed_order=r["observed_order"],
                                  pairwise=", ".join(f"{p:.3f}" for p in r["pairwise_orders"]),
                                  expected=f"{r['expected_order']:g} +- {r['tolerance']:g}",
                                  finest_error=r["finest_error"], cap=r["max_error"], result=ok(r),
                                  change=_change(store, r, run_id), source=_source(r)) for r in rows])
    if kind == "workprecision":
        return pd.DataFrame([dict(engine=r["engine"], series=r["series"], value=r["value"], error=r["error"],
                                  median_s=r["median_s"], min_s=r["min_s"], setup_s=r["setup_s"],
                                  run_s=r["run_s"], repeats=r["repeats"], timed_by=r.get("timed_by", "wall"),
                                  timed_in="" if r.get("timed_in", r["case"]) == r["case"] else r["timed_in"],
                                  source=_source(r)) for r in rows])
    return pd.DataFrame([dict(engine=r["engine"], study=r["name"], parameter=r["parameter"], theory=r["theory"],
                              measured=r["measured"], relative_difference=r["relative_difference"],
                              stable_below=r["stable_below"], unstable_above=r["unstable_above"],
                              tolerance=r["tolerance"], probes=len(r["probes"]), result=ok(r),
                              change=_change(store, r, run_id), source=_source(r)) for r in rows])


def _csv(out, name, df):
    atomic_write(out / "tables" / f"{name}.csv", df.to_csv(index=False))


def _cost_problems():
    from ..cost import problems
    return problems()


def _index(out, ids, rows, scenes, store, run_id, env, quick, with_cost=False, named=()):
    from partival.reference import effects as fx
    from . import summary
    from .. import mutants
    from .matrix import cell, engines_of, html_cell
    engines = engines_of(rows, scenes, named)
    head = "<tr><th>case</th><th>method</th>" + "".join(f"<th>{e}</th>" for e in engines) + \
        "<th>observed order</th><th>stability</th><th>change since previous run</th><th>result from</th></tr>"
    lines = [head]
    for cid in ids:
        scene = scenes.get(cid)
        crow = [r for r in rows if r.get("case") == cid]
        link = f"<a href='cases/{cid}.html'>{cid}</a>" if scene else cid
        cells = [f"<td>{link}<br><span class='note'>{html.escape(scene.title if scene else '')}</span></td>",
                 f"<td>{scene.method if scene else ''}</td>"]
        change = ""
        for e in engines:
            r = next((r for r in crow if r["kind"] == "run" and r.get("engine") == e), None)
            if scene is None:
                cells.append("<td></td>")
                continue
            cells.append(html_cell(cell(scene, e, crow), (r.get("checks") or [None])[0] if r else None))
            if r is not None:
                change = change or _change(store, r, run_id)
        conv = [r for r in crow if r["kind"] == "convergence" and "observed_order" in r]
        cells.append("<td>" + "<br>".join(f"{r['engine']}, {html.escape(r['name'])}: {r['observed_order']:.2f}"
                                          f" {'&#10003;' if r['passed'] else '&#10007;'}" for r in conv) + "</td>")
        stab = [r for r in crow if r["kind"] == "stability" and "theory" in r]
        cells.append("<td>" + "<br>".join(
            f"{html.escape(r['name'])}: {r['measured'] / r['theory'] if r['measured'] else float('nan'):.4f}x"
            f" {'&#10003;' if r['passed'] else '&#10007;'}" for r in stab) + "</td>")
        cells.append(f"<td class='note'>{html.escape(change)}</td>")
        src = [r for r in crow if "reused" in r]
        where = "" if not src else ("the store (" + ", ".join(sorted({r['revision'] if isinstance(r['revision'], str) else '/'.join(r['revision']) for r in src if r['reused']})) + ")"
                                    if all(r["reused"] for r in src) else
                                    "run now" if not any(r["reused"] for r in src) else "partly the store")
        cells.append(f"<td class='note'>{html.escape(where)}</td>")
        lines.append("<tr>" + "".join(cells) + "</tr>")
    links = summary.cost_links(_cost_problems()) if with_cost else {}
    cost = " <a href='cost/index.html'>What accuracy costs, across methods</a>." if with_cost else ""
    body = (f"<h1>partival validation report</h1><p>Each case runs in every engine it names; checks "
            f"compare against analytic solutions, published data or another engine with stated "
            f"tolerances. Run {run_id}. <a href='benchmarks.html'>Benchmarks</a>.{cost}"
            + (" <a href='history.html'>History across revisions</a> (<code>partival history --out</code>)."
               if (out / "history.html").is_file() else "") + "</p>"
            + summary.section(fx.METHODS, ids, scenes, rows, links) + "<h2>Every case</h2>"
            f"<p class='note'>{html.escape(timing_note(env))} "
            f"An engine's cell is n/a with the reason where it did not run the case (the case's stated "
            f"exclusion, the engine's supports(), or a case that does not name it); matrix.json holds them all. "
            f"Each row says whether it was run now or reused from the results store (its content "
            f"key: the scene, the engine and its version, the code it executes; --force runs all again).</p>"
            f"<div class='wide'><table>{''.join(lines)}</table></div>" + mutants.html_section())
    atomic_write(out / "index.html", _page("partival validation report", body, env, quick))
