"""`partival report`: run every case's measurements, store them, write the HTML report.

Layout under --out (default reports/): index.html (case x engine matrix), cases/<id>.html
(checks, convergence, work-precision, stability, each with its figure), figures/*.png,
tables/*.csv (pandas). Every file is written atomically; index.html last.
"""
from __future__ import annotations

import html
import sys
import time
import traceback
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from reference.schema import SceneError
from .. import cases
from ..cases import ROOT
from ..results import Store, atomic_write
from . import figures
from .env import environment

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
    """Every measurement of one case, one row each, each row with its `kind`."""
    from ..convergence import converge
    from ..runner import run_case
    from ..stability import stability
    from ..workprecision import workprecision

    rows = [dict(run_case(scene, e), kind="run") for e in scene.engines]
    steps = [("convergence", lambda: [r for e in scene.engines for r in converge(scene, e)]),
             ("workprecision", lambda: workprecision(scene)),
             ("stability", lambda: stability(scene))]
    for kind, fn in steps:
        try:
            rows += [dict(r, kind=kind) for r in fn()]
        except Exception as e:  # a broken measurement is reported, the report goes on
            rows.append(dict(kind=kind, case=scene.id, engine=None, status="error", passed=False,
                             message=f"{type(e).__name__}: {e}", traceback=traceback.format_exc(limit=4)))
    return rows


def build(out=None, quick=False, only=None, store: Store | None = None) -> int:
    out = Path(out or ROOT / "reports")
    store = store or Store()
    ids = cases.discover()
    if only:
        unknown = sorted(set(only) - set(ids))
        if unknown:
            raise SceneError(unknown[0], "", "unknown case id", sorted(ids))
        ids = {k: v for k, v in ids.items() if k in only}
    tty = sys.stderr.isatty()
    bar = tqdm(total=len(ids), file=sys.stderr, disable=not tty, unit="case")
    all_rows, scenes = [], {}
    for n, (cid, path) in enumerate(ids.items(), 1):
        t0 = time.perf_counter()
        try:
            scene = cases.load(str(path), quick=quick)
            scenes[cid] = scene
            rows = measure(scene)
        except SceneError as e:
            rows = [dict(kind="run", case=cid, engine=None, status="error", checks=[], metrics={},
                         wall_s=0.0, error=str(e), bad_input=True)]
        all_rows += rows
        runs = [r for r in rows if r["kind"] == "run"]
        status = "pass" if runs and all(r["status"] in ("pass", "n/a") for r in runs) and all(
            r.get("passed", True) for r in rows if r["kind"] != "run") else "FAIL"
        line = f"[{n}/{len(ids)}] {cid}: {status} ({time.perf_counter() - t0:.1f} s)"
        (bar.write if tty else print)(line, **({} if tty else dict(file=sys.stderr, flush=True)))
        bar.update(1)
    bar.close()
    bench = [] if only else _benchmarks(quick, tty, bar)
    all_rows += [dict(b, kind="bench") for b in bench]
    from . import cost as cost_pages
    cost_rows = [] if only else cost_pages.measure(quick, store)
    all_rows += cost_rows
    run_id = store.record(all_rows, "report --quick" if quick else "report")
    env = environment()
    if cost_rows:
        cost_pages.write(out, cost_rows, store, env, quick)
    if bench:
        _bench_page(out, bench, env, quick)
    for cid, scene in scenes.items():
        rows = [r for r in all_rows if r.get("case") == cid]
        _case_page(out, scene, rows, store, run_id, env, quick)
    _index(out, ids, all_rows, scenes, store, run_id, env, quick)
    failed = [r for r in all_rows if r.get("status", "pass") in ("fail", "error") or r.get("passed") is False]
    if failed:
        print("failing: " + ", ".join(sorted({f"{r.get('case') or r.get('name')} ({r['kind']})" for r in failed})),
              file=sys.stderr)
    print(f"report: {out / 'index.html'} ({len(ids)} cases, {len(failed)} failing rows)", file=sys.stderr)
    return 0 if not failed else 1


def _benchmarks(quick, tty, bar):
    from ..benchmarks import run_benchmarks
    from ..benchmarks import BENCHMARKS

    out = []
    for name in sorted(BENCHMARKS.load()):
        t0 = time.perf_counter()
        out += run_benchmarks([name], quick)
        line = f"[bench] {name}: {out[-1]['status']} ({time.perf_counter() - t0:.1f} s)"
        print(line, file=sys.stderr, flush=True)
    return out


def _bench_page(out, bench, env, quick):
    body = ["<p><a href='index.html'>&larr; all cases</a></p><h1>Benchmarks</h1>",
            "<p>Throughput measured in one run on this machine (medians of repeats); ratios "
            "compare engines measured side by side. Not timed tests.</p>"]
    for b in bench:
        body.append(f"<h2>{html.escape(b['title'])}</h2>")
        if b.get("error"):
            body.append(f"<p class='error'>error: {html.escape(b['error'])}</p>")
        if b["rows"]:
            df = pd.DataFrame(b["rows"], columns=b["columns"])
            _csv(out, f"bench-{b['name']}", df)
            if b.get("plot"):
                png = out / "figures" / f"bench-{b['name']}.png"
                figures.bench_plot(b, png)
                body.append(f"<img src='figures/{png.name}' alt='{html.escape(b['title'])}'>")
            body.append(_table(df))
        body += [f"<p class='note'>{html.escape(n)}</p>" for n in b["notes"]]
    atomic_write(out / "benchmarks.html", _page("partival benchmarks", "\n".join(body), env, quick))


def _footer(env, quick) -> str:
    pk = ", ".join(f"{k} {v}" for k, v in env["packages"].items())
    return (f"<footer>partival revision {env['revision']} &middot; {env['date']} &middot; "
            f"{'quick mode' if quick else 'full mode'}<br>Python {env['python']}; {pk}<br>"
            f"CPU: {html.escape(env['cpu'])}, {env['cores']} cores; {html.escape(env['platform'])}</footer>")


def _page(title, body, env, quick, depth=0) -> str:
    return (f"<!doctype html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<meta name='viewport' content='width=device-width,initial-scale=1'><style>{CSS}</style></head>"
            f"<body>{body}{_footer(env, quick)}</body></html>")


def _primary_error(run_row):
    checks = run_row.get("checks") or []
    return checks[0]["error"] if checks else None


def _change(store, row, run_id):
    prev = store.previous(row, run_id)
    if prev is None:
        return "first run"
    if row["kind"] == "run":
        a, b = _primary_error(prev), _primary_error(row)
        same = prev.get("status") == row.get("status")
        delta = "" if a is None or b is None else f"; error {a:.3g} -> {b:.3g}"
        return ("unchanged" if same else f"{prev.get('status')} -> {row.get('status')}") + delta
    if row["kind"] == "convergence":
        return f"order {prev['observed_order']:.3f} -> {row['observed_order']:.3f}"
    if row["kind"] == "stability" and prev.get("measured") and row.get("measured"):
        return f"boundary {prev['measured']:.6g} -> {row['measured']:.6g}"
    return ""


def _case_page(out, scene, rows, store, run_id, env, quick):
    cid = scene.id
    body = [f"<p><a href='../index.html'>&larr; all cases</a></p><h1>{html.escape(scene.title)}</h1>",
            f"<p><code>{cid}</code> &middot; method <code>{scene.method}</code> &middot; "
            f"<code>{html.escape(str(Path(scene.path).relative_to(ROOT) if Path(scene.path).is_relative_to(ROOT) else scene.path))}</code></p>",
            f"<p>{html.escape(scene.description)}</p>"]
    runs = [r for r in rows if r["kind"] == "run"]
    body.append("<h2>Checks</h2>")
    for r in runs:
        body.append(f"<p>Engine <b>{r['engine']}</b>: <span class='{_cls(r['status'])}'>&nbsp;{r['status']}&nbsp;</span> "
                    f"in {r['wall_s']:.2f} s &middot; change since the previous run: {_change(store, r, run_id)}</p>")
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
        fig(good, png, scene.title)
        body.append(f"<img src='../figures/{png.name}' alt='{kind} figure for {cid}'>")
        df = _kind_table(kind, good, store, run_id)
        _csv(out, f"{cid}-{kind}", df)
        body.append(_table(df, "result"))
    body += _artifacts(out, scene)
    body.append(f"<h2>Scene file</h2><details><summary>{html.escape(Path(scene.path).name)}</summary>"
                f"<pre>{html.escape(Path(scene.path).read_text())}</pre></details>")
    atomic_write(out / "cases" / f"{cid}.html", _page(scene.title, "\n".join(body), env, quick))


def _artifacts(out, scene) -> list[str]:
    from ..artifacts import ARTIFACTS

    fn = ARTIFACTS.load().get(scene.method)
    if fn is None:
        return []
    body = ["<h2>Pictures and files</h2>"]
    try:
        items = fn(scene, out / "artifacts" / scene.id)
    except Exception as e:  # a broken picture is reported, the report goes on
        return body + [f"<p class='error'>artifacts failed: {html.escape(f'{type(e).__name__}: {e}')}</p>"]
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
                                  change=_change(store, r, run_id)) for r in rows])
    if kind == "workprecision":
        return pd.DataFrame([dict(engine=r["engine"], series=r["series"], value=r["value"], error=r["error"],
                                  median_s=r["median_s"], min_s=r["min_s"], setup_s=r["setup_s"],
                                  run_s=r["run_s"], repeats=r["repeats"]) for r in rows])
    return pd.DataFrame([dict(engine=r["engine"], study=r["name"], parameter=r["parameter"], theory=r["theory"],
                              measured=r["measured"], relative_difference=r["relative_difference"],
                              stable_below=r["stable_below"], unstable_above=r["unstable_above"],
                              tolerance=r["tolerance"], probes=len(r["probes"]), result=ok(r),
                              change=_change(store, r, run_id)) for r in rows])


def _csv(out, name, df):
    atomic_write(out / "tables" / f"{name}.csv", df.to_csv(index=False))


def _index(out, ids, rows, scenes, store, run_id, env, quick):
    engines = sorted({r["engine"] for r in rows if r["kind"] == "run" and r.get("engine")})
    head = "<tr><th>case</th><th>method</th>" + "".join(f"<th>{e}</th>" for e in engines) + \
        "<th>observed order</th><th>stability</th><th>change since previous run</th></tr>"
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
            if r is None:
                cells.append("<td></td>")
                continue
            first = (r.get("checks") or [None])[0]
            what = "" if first is None or first["observed"] is None else \
                f"<br><span class=note>{html.escape(first['quantity'][:40])}: {first['observed']:.4g}</span>"
            cells.append(f"<td class='{_cls(r['status'])}'>{r['status']}{what}</td>")
            change = change or _change(store, r, run_id)
        conv = [r for r in crow if r["kind"] == "convergence" and "observed_order" in r]
        cells.append("<td>" + "<br>".join(f"{r['engine']}, {html.escape(r['name'])}: {r['observed_order']:.2f}"
                                          f" {'&#10003;' if r['passed'] else '&#10007;'}" for r in conv) + "</td>")
        stab = [r for r in crow if r["kind"] == "stability" and "theory" in r]
        cells.append("<td>" + "<br>".join(
            f"{html.escape(r['name'])}: {r['measured'] / r['theory'] if r['measured'] else float('nan'):.4f}x"
            f" {'&#10003;' if r['passed'] else '&#10007;'}" for r in stab) + "</td>")
        cells.append(f"<td class='note'>{html.escape(change)}</td>")
        lines.append("<tr>" + "".join(cells) + "</tr>")
    body = (f"<h1>partival validation report</h1><p>Each case runs in every engine it names; checks "
            f"compare against analytic solutions, published data or another engine with stated "
            f"tolerances. Run {run_id}. <a href='benchmarks.html'>Benchmarks</a>.</p>"
            f"<table>{''.join(lines)}</table>")
    atomic_write(out / "index.html", _page("partival validation report", body, env, quick))
