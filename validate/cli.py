"""The command line: `partival list | run | converge | workprecision | stability | report`.

Its --json output is a contract other tools parse: one JSON object per line, with the keys
documented in README.md. Keys are only ever added, never renamed. Exit status: 0 all passed,
1 a check failed or a run errored, 2 bad input (the message names file, key, valid choices).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from partival.reference.schema import SceneError
from partival.reference.scene import parse_set
from . import cases
from .interrupt import handled, held, status
from .results import Store, unusable


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="partival", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    def parallel(sp, cache_default=False):
        sp.add_argument("-j", "--jobs", type=_positive, default=1, metavar="N",
                        help="worker processes (default 1: this process, one task after another)")
        sp.add_argument("--scheduler", metavar="ADDRESS",
                        help="run the tasks on a dask cluster: tcp://host:8786, or 'local' for a LocalCluster of -j workers")
        sp.add_argument("--timeout", type=_seconds, default=None, metavar="S",
                        help="wall-clock limit of one task (runs it in a worker process that can be stopped)")
        sp.add_argument("--force", action="store_true", help="run every unit again (the results store answers nothing)")
        if not cache_default:
            sp.add_argument("--cache", action="store_true",
                            help="answer units whose content key is in the results store from it")

    def common(sp, many=True):
        sp.add_argument("case", nargs="+" if many else None, help="case id (method.name) or path to a TOML file")
        sp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scene value, e.g. time.dt=0.01 (repeatable)")
        sp.add_argument("--json", action="store_true", help="one JSON object per line")
        sp.add_argument("--quick", action="store_true", help="apply the case's [quick] overrides")
        sp.add_argument("--store", help=STORE_HELP)

    sp = sub.add_parser("list", help="list the cases and the measurements they declare")
    sp.add_argument("--json", action="store_true")
    sp = sub.add_parser("run", help="run cases and check them against their references")
    common(sp)
    sp.add_argument("--engine", action="append", help="engine(s) to run (default: the case's engines)")
    sp.add_argument("--unsafe", action="store_true", help="run even beyond the pre-flight stability limit")
    sp.add_argument("--np", type=_positive, default=1, help="MPI ranks for engines that support them (LAMMPS)")
    sp.add_argument("--junit", metavar="FILE", help="also write the checks as JUnit XML (one test case per check)")
    parallel(sp)
    sp = sub.add_parser("converge", help="convergence studies: observed order of accuracy")
    common(sp, many=False)
    sp.add_argument("--engine", default="reference")
    sp.add_argument("--np", type=_positive, default=1, help="MPI ranks for engines that support them (LAMMPS)")
    parallel(sp)
    sp = sub.add_parser("workprecision", help="error against wall time, every engine")
    common(sp, many=False)
    sp.add_argument("--engine", action="append")
    sp.add_argument("--np", type=_positive, default=1, help="MPI ranks for engines that support them (LAMMPS)")
    sp.add_argument("--cache", action="store_true", help="answer points whose content key is in the results store from it")
    sp = sub.add_parser("stability", help="measured stability boundary against theory")
    common(sp, many=False)
    sp.add_argument("--engine", default="reference")
    sp.add_argument("--np", type=_positive, default=1, help="MPI ranks for engines that support them (LAMMPS)")
    parallel(sp)
    sp = sub.add_parser("history", help="an engine's results across revisions, changes beyond their noise flagged")
    sp.add_argument("--engine", action="append", default=[], help="only this engine (repeatable)")
    sp.add_argument("--case", action="append", default=[], help="only these case ids or globs (repeatable)")
    sp.add_argument("--json", action="store_true", help="one JSON object per series")
    sp.add_argument("--out", help="also write OUT/history.html with a figure per case and engine")
    sp.add_argument("--fail-on-change", action="store_true",
                    help="exit 1 when a series' latest revision is a flagged change (for CI)")
    sp.add_argument("--store", help=STORE_HELP)
    sp = sub.add_parser("engines", help="every engine (built-in and plugged in), its version and methods")
    sp.add_argument("--json", action="store_true")
    sp.add_argument("--contract", action="store_true",
                    help="print the trajectory contract every engine meets (its section of docs/engines.md)")
    sp = sub.add_parser("effects", help="the effect registry (methods, tables, effects, models, parameters)")
    sp.add_argument("--markdown", action="store_true", help="print cases/README.md")
    sp = sub.add_parser("bench", help="throughput benchmarks (measured in one run, ratios to peers)")
    sp.add_argument("name", nargs="*", help="benchmark names (default all)")
    sp.add_argument("--quick", action="store_true", help="small sizes")
    sp.add_argument("--json", action="store_true")
    sp.add_argument("--store", help=STORE_HELP)
    sp = sub.add_parser("report", help="regenerate the HTML report")
    sp.add_argument("--quick", action="store_true", help="the short mode of every case")
    sp.add_argument("--out", help="output folder (default: reports/ of the partival checkout, not of the "
                    "current directory)")
    sp.add_argument("--case", action="append", help="only these cases: an id, a TOML path or a glob of "
                    "either, e.g. 'dem.*' (repeatable)")
    sp.add_argument("--engine", action="append", help="also run this installed engine (built-in, plug-in or "
                    "external) on every case it supports; n/a with the reason elsewhere (repeatable)")
    sp.add_argument("--junit", metavar="FILE", help="also write every check as JUnit XML")
    sp.add_argument("--json", action="store_true", help="print the case x engine matrix, one JSON object a cell")
    sp.add_argument("--store", help=STORE_HELP)
    sp.add_argument("--np", type=_positive, default=1, help="MPI ranks of the LAMMPS runs")
    sp.add_argument("--no-cache", action="store_true", help="neither reuse nor keep results in the store's cache")
    sp.add_argument("--timing", choices=("alone", "beside"), default="alone",
                    help="alone: the timed work (work-precision, benchmarks, cost pages) after the parallel "
                         "phase, the other workers idle; beside: on one worker kept for it while the others "
                         "run the checks (benchmarks on several cores still alone, last)")
    parallel(sp, cache_default=True)
    from .cost.command import add_parser as cost_parser
    cost_parser(sub)
    from .mutants import add_parser as mutants_parser
    mutants_parser(sub)
    return p


def _positive(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive number of ranks, got {text!r}")
    return n


MAX_TIMEOUT = 1e7  # s (116 days); the waits beneath take no more (inf: an OverflowError traceback)


def _seconds(text: str) -> float:
    try:
        t = float(text)
    except ValueError:
        t = 0.0
    if not 0 < t <= MAX_TIMEOUT:
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds up to {MAX_TIMEOUT:g} "
                                         f"(no limit: leave the option out), got {text!r}")
    return t


def _session(args, store, reuse=None, trajectories=False):
    from .session import Session
    reuse = getattr(args, "cache", False) if reuse is None else reuse
    return Session(getattr(args, "jobs", 1), getattr(args, "scheduler", None), getattr(args, "timeout", None),
                   store, reuse=reuse, force=getattr(args, "force", False), np=getattr(args, "np", 1),
                   trajectories=trajectories)


def finite(row, where=""):
    """A copy of `row` with every NaN or infinity replaced by null, and the dotted keys that
    held one listed under "nonfinite" (strict JSON parsers refuse NaN)."""
    bad = []

    def clean(v, key):
        if isinstance(v, float) and not math.isfinite(v):
            bad.append(f"{key}: {v!r}")
            return None
        if isinstance(v, dict):
            return {k: clean(x, f"{key}.{k}" if key else k) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x, f"{key}.{i}") for i, x in enumerate(v)]
        if hasattr(v, "tolist"):  # numpy scalars and arrays
            return clean(v.tolist(), key)
        return v
    out = clean(row, where)
    if bad:
        out["nonfinite"] = sorted(set(out.get("nonfinite") or []) | set(bad))
    return out


def _emit(rows, as_json, human):
    for r in rows:
        print(json.dumps(finite(r), allow_nan=False) if as_json else human(r), flush=True)


def _engines(names) -> list[str]:
    """Check engine names from the command line (SceneError naming --engine)."""
    from .adapters import ENGINES
    ENGINES.load()
    for i, name in enumerate(names or ()):
        if name not in ENGINES:
            raise SceneError("--engine", "", f"unknown engine {name!r}", sorted(ENGINES))
        if name in names[:i]:  # it would run (and be stored) twice
            raise SceneError("--engine", "", f"engine {name!r} is given twice (each engine once)")
    return list(names or ())


STORE_HELP = "results store folder (default $PARTIVAL_STORE, else reports/runs of the partival checkout)"


def _folder(option: str, given: str | None, default, what: str):
    """The folder an option names (`default` where it is left out), refused (SceneError naming
    the option) before any work where it is empty, not a folder or cannot be written."""
    if given is not None and not given.strip():
        raise SceneError(option, "", f"an empty path names no folder (without the option: {default})")
    path = Path(given) if given is not None else Path(default)
    reason = unusable(path, what)
    if reason:
        raise SceneError(option, "", reason)
    return path


def _junit(args) -> Path | None:
    """The --junit file, refused (SceneError) before any work where it cannot be written."""
    given = getattr(args, "junit", None)
    if given is None:
        return None
    path = Path(given)
    if not given.strip() or path.is_dir():
        raise SceneError("--junit", "", f"{given!r} names no file (a path such as results/partival.xml)")
    reason = unusable(path.parent if str(path.parent) else Path("."), "JUnit folder")
    if reason:
        raise SceneError("--junit", "", reason)
    return path


def _store(args) -> Store:
    return Store(_folder("--store", args.store, Store().root, "results store"))


def _sets(args) -> dict:
    return dict(parse_set(s) for s in args.set)


def cmd_list(args) -> int:
    rows, found = [], cases.discover()
    if not found:  # an empty list and exit 0 read as "no problem"
        raise SceneError("PARTIVAL_CASES" if "PARTIVAL_CASES" in os.environ else "cases", "",
                         f"no case file <method>/<name>.toml under {cases.CASES}")
    for cid, path in found.items():
        try:
            s = cases.load(str(path))
            rows.append(dict(id=cid, method=s.method, path=str(path), title=s.title,
                             engines=list(s.engines), measurements=s.measurements(), exclude=dict(s.exclude)))
        except SceneError as e:
            rows.append(dict(id=cid, method=path.parent.name, path=str(path), title=None,
                             measurements=[], error=str(e), reason=str(e)))
    _emit(rows, args.json, lambda r: f"{r['id']:40s} {','.join(r['measurements']):38s} {r['title'] or r['error']}")
    return 2 if any("error" in r for r in rows) else 0


def _human_run(r):
    lines = [f"{r['status'].upper():5s} {r['case']} [{r['engine']}] {r['wall_s']:.2f} s"]
    for c in r["checks"]:
        mark = "ok " if c["passed"] else "BAD"
        lines.append(f"   {mark} {c['quantity']}: observed {c['observed']!r} {c['comparison']} "
                     f"{c['expected']!r} (error {c['error']!r}, tolerance {c['tolerance']!r})")
    if r.get("error"):
        lines.append(f"   error: {r['error']}")
    lines += [f"   note: {n}" for n in r.get("notes", [])]
    return "\n".join(lines)


def cmd_run(args) -> int:
    from .runner import case_plan, refusals

    engines, store, junit = _engines(args.engine), _store(args), _junit(args)
    rows, work = [], []
    for ref in cases.expand(args.case):
        try:
            scene = cases.load(ref, _sets(args), args.quick)
        except SceneError as e:
            work.append(dict(case=ref, engine=None, status="error", checks=[], metrics={}, wall_s=0.0,
                             notes=[], error=str(e), reason=str(e), bad_input=True))
            continue
        other = next((w[0].path for w in work if isinstance(w, tuple) and w[0].id == scene.id
                      and Path(w[0].path).resolve() != Path(scene.path).resolve()), None)
        if other:  # the store and the report tell cases apart by id
            raise SceneError(scene.path, "case.id", f"the case id {scene.id!r} is also {other}'s: "
                             "two cases of one id cannot be told apart in the results")
        work += [(scene, engine) for engine in engines or scene.engines]
    refused = refusals(work, args.unsafe)  # every file and run vetted before any runs
    if refused:
        _emit(refused, args.json, _human_run)
        store.record([dict(r, kind="run") for r in refused], "run")
        if junit:
            from .junit import write
            write(junit, [dict(r, kind="run") for r in refused], "partival run")
        if not args.json:
            print("\n".join(f"partival: {r['error']}" for r in refused), file=sys.stderr)
        return 2
    with _session(args, store) as session:
        key = _run_key(session, args.unsafe) if session.cache is not None else None
        plans = [_given(w) if isinstance(w, dict) else case_plan(w[0], w[1], args.unsafe, key=key)
                 for w in work]
        try:
            _in_order(session, plans, rows, lambda r: _emit([r], args.json, _human_run))
        finally:  # also on Ctrl-C or SIGTERM: every finished row is kept
            with held():
                store.record([dict(r, kind="run") for r in rows], "run")
                if junit:
                    from .junit import write
                    write(junit, [dict(r, kind="run") for r in rows], "partival run")
    if any(r.get("bad_input") for r in rows):
        for r in rows:
            if r.get("bad_input") and not args.json:
                print(f"partival: {r['error']}", file=sys.stderr)
        return 2
    return 0 if all(r["status"] in ("pass", "n/a") for r in rows) else 1


def _run_key(session, unsafe):
    from .runner import compared_with
    from partival.reference.scene import thaw

    def key(s, engine, specs):
        partners = sorted(set().union(*[compared_with(e) for e in specs])) if specs else []
        return session.key("run", s, [engine, *partners], [thaw(e) for e in specs], engine=engine, unsafe=unsafe)
    return key


def _given(value):
    """A plan that is already done (a row that needs no task)."""
    return value
    yield  # noqa: unreachable - makes this a generator


def _in_order(session, plans, rows, emit, **kw):
    """Drive plans; append each row to `rows` (and emit it) in the order given, as soon as it
    and every row before it are done."""
    ready, nxt = {}, [0]

    def done(i, outcome):
        ready[i] = outcome
        while nxt[0] in ready:
            value = ready.pop(nxt[0]).get()
            for r in (value if isinstance(value, list) else [value]):
                rows.append(r)
                emit(r)
            nxt[0] += 1
    session.drive(plans, on_done=done, **kw)


TABLES = {"convergence": "[[convergence]]", "workprecision": "[workprecision]", "stability": "[[stability]]"}


def _measure(args, plan, kind, human) -> int:
    engines = args.engine if isinstance(args.engine, list) else [args.engine]
    _engines([e for e in engines if e])
    store = _store(args)
    scene = cases.load(args.case, _sets(args), args.quick)
    rows = []

    def line(r):
        if r.get("status") == "n/a":
            return f"N/A   {r['case']} [{r['engine']}]: {r['reason']}"
        return human(r)
    if not getattr(scene, kind):
        rows = [dict(case=scene.id, engine=e, name=None, status="n/a",
                     reason=f"the case declares no {TABLES[kind]} table")
                for e in ([x for x in engines if x] or ["reference"])]
        _emit(rows, args.json, line)
        store.record([dict(r, kind=kind) for r in rows], kind)
    else:
        from . import progress
        with _session(args, store) as session, progress.bar(f"{scene.id} {kind}") as bar:
            try:
                _in_order(session, [plan(scene, session.key)], rows, lambda r: _emit([r], args.json, line),
                          timing=kind == "workprecision", **progress.hooks(bar))
            finally:  # also on Ctrl-C or SIGTERM
                with held():
                    store.record([dict(r, kind=kind) for r in rows], kind)
    return 0 if all(r.get("passed", True) for r in rows) else 1


def _g(x, fmt=".3e"):
    return "n/a" if x is None or not math.isfinite(x) else format(x, fmt)


def cmd_converge(args) -> int:
    from .convergence import converge_plan

    def human(r):
        pts = ", ".join(f"{v:g}: {_g(e)}" for v, e in zip(r["values"], r["errors"]))
        return (f"{'PASS' if r['passed'] else 'FAIL'} {r['case']} {r['name']}: order {_g(r['observed_order'], '.3f')} "
                f"(expected {r['expected_order']:g} +- {r['tolerance']:g}); {r['parameter']} -> {pts}")
    return _measure(args, lambda s, key: converge_plan(s, args.engine, key=key), "convergence", human)


def cmd_workprecision(args) -> int:
    from .workprecision import workprecision_plan

    def human(r):
        return (f"{r['case']} [{r['engine']}] {r['series']} {r['parameter']}={r['value']:g}: error {_g(r['error'])}, "
                f"median {r['median_s']:.4f} s, min {r['min_s']:.4f} s")
    return _measure(args, lambda s, key: workprecision_plan(s, args.engine, key=key), "workprecision", human)


def cmd_stability(args) -> int:
    from .stability import stability_plan

    def human(r):
        got = "not bracketed" if r["measured"] is None else f"{r['measured']:.6g} ({r['relative_difference']:+.2e})"
        return (f"{'PASS' if r['passed'] else 'FAIL'} {r['case']} {r['name']}: {r['parameter']} boundary "
                f"{got}; theory {r['theory']:.6g}")
    return _measure(args, lambda s, key: stability_plan(s, args.engine, key=key), "stability", human)


def cmd_bench(args) -> int:
    from .benchmarks import BENCHMARKS, run_benchmarks
    store = _store(args)
    BENCHMARKS.load()
    for name in args.name:
        if name not in BENCHMARKS:
            raise SceneError("bench", "", f"unknown benchmark {name!r}", sorted(BENCHMARKS))
    rows = run_benchmarks(args.name, args.quick)

    def human(r):
        lines = [f"{r['name']}: {r['title']}" + (f"  ERROR {r['error']}" if r.get("error") else "")]
        lines += ["   " + "  ".join(f"{c}={row.get(c)!r}" for c in r["columns"]) for row in r["rows"]]
        return "\n".join(lines + [f"   note: {n}" for n in r["notes"]])
    _emit(rows, args.json, human)
    store.record([dict(r, kind="bench") for r in rows], "bench")
    return 0 if all(r["status"] == "pass" for r in rows) else 1


def cmd_effects(args) -> int:
    from .schema_doc import markdown

    print(markdown())
    return 0


def cmd_report(args) -> int:
    # the folders, the engines and the JUnit file are refused before the report's pages load
    # (pandas and matplotlib: a second of a refusal's 1.3 s)
    out = _folder("--out", args.out, cases.WORK / "reports", "report folder")
    store, engines, junit = _store(args), _engines(args.engine), _junit(args)
    from .report import build
    try:
        return build(out=out, quick=args.quick, only=args.case, store=store, jobs=args.jobs,
                     scheduler=args.scheduler, timeout=args.timeout, force=args.force, np=args.np,
                     reuse=not args.no_cache, timing=args.timing, engines=engines,
                     junit=junit, as_json=args.json)
    except OSError as e:  # the disk filled up while the pages were written (after the rows were kept)
        if not e.filename or out.resolve() not in Path(e.filename).resolve().parents:
            raise
        raise SceneError("--out", "", f"cannot write {e.filename}: {e.strerror}; the rows are kept in the "
                                      "results store") from None


def cmd_history(args) -> int:
    from . import history
    store = _store(args)
    out = _folder("--out", args.out, None, "history folder") if args.out is not None else None
    rows = history.history(store, args.engine, args.case)
    _emit(rows, args.json, history.human)
    if not rows and not args.json:  # silence would read as "no change"
        print(f"partival: the results store {store.root} holds no run, study or benchmark result yet", file=sys.stderr)
    if out is not None:
        from .env import environment
        print(f"history: {history.page(out, rows, environment())}", file=sys.stderr)
    latest = [r for r in rows if r["points"] and r["points"][-1]["changed"]]
    if latest and not args.json:
        print("partival: changed at the latest revision: " + "; ".join(
            f"{r['case']} [{r['engine']}] {r['measure']}" for r in latest), file=sys.stderr)
    return 1 if latest and args.fail_on_change else 0


def cmd_engines(args) -> int:
    from .adapters import ENGINES, GROUP, describe
    if args.contract:
        from .observables.contract import markdown
        print(markdown(), end="")
        return 0
    ENGINES.load()
    rows = [describe(name) for name in sorted(ENGINES)]
    _emit(rows, args.json, lambda r: f"{r['name']:14s} {r['version'] or '-':58s} {','.join(r['methods']) or '-':32s} "
                                      f"{r['origin']}" + (f"  [n/a: {r['reason']}]" if r["reason"] else ""))
    if not args.json:
        print(f"(engines from other packages register under the entry-point group {GROUP!r})", file=sys.stderr)
    for name, where in sorted(ENGINES.shadowed.items()):
        print(f"warning: {'; '.join(where)} declares engine {name!r}, a built-in name: the built-in runs, "
              "the plug-in is not loaded (rename its entry point)", file=sys.stderr)
    return 0


def cmd_cost(args) -> int:
    from .cost.command import run

    return run(args, _store(args), _emit)


def cmd_mutants(args) -> int:
    from .mutants import command

    return command(args, _emit)


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    # a crash in native code (numba, LAMMPS's library, VTK) prints where Python was, on stderr:
    # one CI run's report ended by SIGSEGV when a SIGTERM came, and left nothing to read
    import faulthandler
    if not faulthandler.is_enabled() and sys.stderr is not None and hasattr(sys.stderr, "fileno"):
        try:
            faulthandler.enable()
        except (OSError, ValueError):  # a stderr without a file descriptor (io.UnsupportedOperation is both)
            pass
    try:
        with handled():  # SIGTERM takes Ctrl-C's path (partival.validate.interrupt)
            return {"list": cmd_list, "run": cmd_run, "converge": cmd_converge,
                    "workprecision": cmd_workprecision, "stability": cmd_stability,
                    "bench": cmd_bench, "effects": cmd_effects, "report": cmd_report,
                    "engines": cmd_engines, "history": cmd_history, "cost": cmd_cost, "mutants": cmd_mutants}[args.command](args)
    except SceneError as e:
        print(f"partival: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:
        how = "terminated (SIGTERM)" if status(e) == 143 else "interrupted"
        print(f"partival: {how}; the finished rows are kept in the results store", file=sys.stderr)
        return status(e)
    except BrokenPipeError:  # the reader went away (`partival list | head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
