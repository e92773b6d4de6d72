"""The command line: `partival list | run | converge | workprecision | stability | report`.

Its --json output is a contract other tools parse: one JSON object per line, with the keys
documented in README.md. Keys are only ever added, never renamed. Exit status: 0 all passed,
1 a check failed or a run errored, 2 bad input (the message names file, key, valid choices).
"""
from __future__ import annotations

import argparse
import json
import os
import sys

from reference.schema import SceneError
from reference.scene import parse_set
from . import cases
from .results import Store


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="partival", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    def common(sp, many=True):
        sp.add_argument("case", nargs="+" if many else None, help="case id (method.name) or path to a TOML file")
        sp.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scene value, e.g. time.dt=0.01 (repeatable)")
        sp.add_argument("--json", action="store_true", help="one JSON object per line")
        sp.add_argument("--quick", action="store_true", help="apply the case's [quick] overrides")
        sp.add_argument("--store", help="results store folder (default reports/runs)")

    sp = sub.add_parser("list", help="list the cases and the measurements they declare")
    sp.add_argument("--json", action="store_true")
    sp = sub.add_parser("run", help="run cases and check them against their references")
    common(sp)
    sp.add_argument("--engine", action="append", help="engine(s) to run (default: the case's engines)")
    sp.add_argument("--unsafe", action="store_true", help="run even beyond the pre-flight stability limit")
    sp.add_argument("--np", type=int, default=1, help="MPI ranks for engines that support them (LAMMPS)")
    sp = sub.add_parser("converge", help="convergence studies: observed order of accuracy")
    common(sp, many=False)
    sp.add_argument("--engine", default="reference")
    sp = sub.add_parser("workprecision", help="error against wall time, every engine")
    common(sp, many=False)
    sp.add_argument("--engine", action="append")
    sp = sub.add_parser("stability", help="measured stability boundary against theory")
    common(sp, many=False)
    sp.add_argument("--engine", default="reference")
    sp = sub.add_parser("effects", help="the effect registry (methods, tables, effects, models, parameters)")
    sp.add_argument("--markdown", action="store_true", help="print cases/README.md")
    sp = sub.add_parser("bench", help="throughput benchmarks (measured in one run, ratios to peers)")
    sp.add_argument("name", nargs="*", help="benchmark names (default all)")
    sp.add_argument("--quick", action="store_true", help="small sizes")
    sp.add_argument("--json", action="store_true")
    sp.add_argument("--store", help="results store folder (default reports/runs)")
    sp = sub.add_parser("report", help="regenerate the HTML report")
    sp.add_argument("--quick", action="store_true", help="the short mode of every case")
    sp.add_argument("--out", help="output folder (default reports/)")
    sp.add_argument("--case", action="append", help="only these case ids (repeatable)")
    sp.add_argument("--store", help="results store folder (default reports/runs)")
    return p


def _emit(rows, as_json, human):
    for r in rows:
        print(json.dumps(r, default=float) if as_json else human(r), flush=True)


def _sets(args) -> dict:
    return dict(parse_set(s) for s in args.set)


def cmd_list(args) -> int:
    rows = []
    for cid, path in cases.discover().items():
        try:
            s = cases.load(str(path))
            rows.append(dict(id=cid, method=s.method, path=str(path), title=s.title,
                             engines=list(s.engines), measurements=s.measurements()))
        except SceneError as e:
            rows.append(dict(id=cid, method=path.parent.name, path=str(path), title=None,
                             measurements=[], error=str(e)))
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
    from .runner import run_case

    os.environ["PARTIVAL_LAMMPS_NP"] = str(args.np)
    rows = []
    for ref in args.case:
        try:
            scene = cases.load(ref, _sets(args), args.quick)
        except SceneError as e:
            row = dict(case=ref, engine=None, status="error", checks=[], metrics={}, wall_s=0.0,
                       notes=[], error=str(e), bad_input=True)
            rows.append(row)
            _emit([row], args.json, _human_run)
            continue
        for engine in args.engine or scene.engines:
            row = run_case(scene, engine, args.unsafe)
            rows.append(row)
            _emit([row], args.json, _human_run)
    Store(args.store).record([dict(r, kind="run") for r in rows], "run")
    if any(r.get("bad_input") for r in rows):
        for r in rows:
            if r.get("bad_input") and not args.json:
                print(f"partival: {r['error']}", file=sys.stderr)
        return 2
    return 0 if all(r["status"] in ("pass", "n/a") for r in rows) else 1


def _measure(args, fn, kind, human) -> int:
    scene = cases.load(args.case, _sets(args), args.quick)
    rows = fn(scene)

    def line(r):
        if r.get("status") == "n/a":
            return f"N/A   {r['case']} [{r['engine']}]: {r['reason']}"
        return human(r)
    _emit(rows, args.json, line)
    Store(args.store).record([dict(r, kind=kind) for r in rows], kind)
    return 0 if all(r.get("passed", True) for r in rows) else 1


def cmd_converge(args) -> int:
    from .convergence import converge

    def human(r):
        pts = ", ".join(f"{v:g}: {e:.3e}" for v, e in zip(r["values"], r["errors"]))
        return (f"{'PASS' if r['passed'] else 'FAIL'} {r['case']} {r['name']}: order {r['observed_order']:.3f} "
                f"(expected {r['expected_order']:g} +- {r['tolerance']:g}); {r['parameter']} -> {pts}")
    return _measure(args, lambda s: converge(s, args.engine), "convergence", human)


def cmd_workprecision(args) -> int:
    from .workprecision import workprecision

    def human(r):
        return (f"{r['case']} [{r['engine']}] {r['series']} {r['parameter']}={r['value']:g}: error {r['error']:.3e}, "
                f"median {r['median_s']:.4f} s, min {r['min_s']:.4f} s")
    return _measure(args, lambda s: workprecision(s, args.engine), "workprecision", human)


def cmd_stability(args) -> int:
    from .stability import stability

    def human(r):
        got = "not bracketed" if r["measured"] is None else f"{r['measured']:.6g} ({r['relative_difference']:+.2e})"
        return (f"{'PASS' if r['passed'] else 'FAIL'} {r['case']} {r['name']}: {r['parameter']} boundary "
                f"{got}; theory {r['theory']:.6g}")
    return _measure(args, lambda s: stability(s, args.engine), "stability", human)


def run_benchmarks(names=None, quick=False) -> list[dict]:
    """Run benchmarks; one row each: name, title, columns, rows, notes (or status error)."""
    from .benchmarks import BENCHMARKS

    BENCHMARKS.load()
    out = []
    for name in names or sorted(BENCHMARKS):
        fn = BENCHMARKS.get_fn(name)
        try:
            res = fn(quick)
            out.append(dict(name=name, title=fn.title, status="pass", columns=res["columns"],
                            rows=res["rows"], notes=res.get("notes", []), quick=quick,
                            **({"plot": res["plot"]} if "plot" in res else {})))
        except Exception as e:  # one failing benchmark never stops the others
            out.append(dict(name=name, title=fn.title, status="error", columns=[], rows=[],
                            notes=[], error=f"{type(e).__name__}: {e}", quick=quick))
    return out


def cmd_bench(args) -> int:
    try:
        rows = run_benchmarks(args.name, args.quick)
    except KeyError as e:
        print(f"partival: {e.args[0]}", file=sys.stderr)
        return 2

    def human(r):
        lines = [f"{r['name']}: {r['title']}" + (f"  ERROR {r['error']}" if r.get("error") else "")]
        lines += ["   " + "  ".join(f"{c}={row.get(c)!r}" for c in r["columns"]) for row in r["rows"]]
        return "\n".join(lines + [f"   note: {n}" for n in r["notes"]])
    _emit(rows, args.json, human)
    Store(args.store).record([dict(r, kind="bench") for r in rows], "bench")
    return 0 if all(r["status"] == "pass" for r in rows) else 1


def cmd_effects(args) -> int:
    from .schema_doc import markdown

    print(markdown())
    return 0


def cmd_report(args) -> int:
    from .report import build

    return build(out=args.out, quick=args.quick, only=args.case, store=Store(args.store))


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        return {"list": cmd_list, "run": cmd_run, "converge": cmd_converge,
                "workprecision": cmd_workprecision, "stability": cmd_stability,
                "bench": cmd_bench, "effects": cmd_effects, "report": cmd_report}[args.command](args)
    except SceneError as e:
        print(f"partival: {e}", file=sys.stderr)
        return 2
