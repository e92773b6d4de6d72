"""The HTML report: index matrix, case pages with figures, environment footer, store."""
import subprocess
import sys

from partival.validate.report import build
from partival.validate.results import Store


def test_quick_report_subset(tmp_path):
    out, store = tmp_path / "rep", Store(tmp_path / "runs")
    ids = ["mass_spring.harmonic", "mass_spring.chain"]
    assert build(out=out, quick=True, only=ids, store=store) == 0
    index = (out / "index.html").read_text()
    for cid in ids:
        assert f"cases/{cid}.html" in index
        page = (out / "cases" / f"{cid}.html").read_text()
        assert "revision" in page and "numpy" in page and "cores" in page  # environment footer
    assert (out / "figures" / "mass_spring.harmonic-convergence.png").stat().st_size > 1000
    assert (out / "figures" / "mass_spring.harmonic-workprecision.png").stat().st_size > 1000
    assert (out / "figures" / "mass_spring.chain-stability.png").stat().st_size > 1000
    assert "first run" in index
    build(out=out, quick=True, only=ids, store=store)  # a second run shows the change
    assert "unchanged" in (out / "index.html").read_text()
    assert len(store.runs()) == 2


def test_report_progress_lines_when_not_a_terminal(tmp_path):
    p = subprocess.run([sys.executable, "-m", "partival", "report", "--quick", "--case", "mass_spring.damped",
                        "--out", str(tmp_path / "r"), "--store", str(tmp_path / "s")],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert "[1/1] mass_spring.damped: pass" in p.stderr
    assert "\r" not in p.stderr, "no progress bar when stderr is not a terminal"


def test_measurements_of_an_engine_that_is_not_installed_are_n_a(monkeypatch):
    """A peer that is missing makes its convergence and work-precision rows n/a with the reason."""
    from partival.validate import adapters, cases
    from partival.validate.convergence import converge
    from partival.validate.workprecision import workprecision

    ref = adapters.get("reference")
    monkeypatch.setitem(adapters.ENGINES, "absent", adapters.Adapter("absent", lambda s: "not installed here",
                                                                    ref.run))
    s = cases.load("mass_spring.harmonic", quick=True)
    rows = workprecision(s, engines=["absent", "reference"])
    assert rows[0] == dict(case=s.id, engine="absent", series=None, status="n/a", reason="not installed here")
    assert all("median_s" in r for r in rows[1:])
    assert {r["status"] for r in converge(s, "absent")} == {"n/a"}


def test_workprecision_warms_up_once_per_series_on_its_cheapest_point(monkeypatch):
    """One untimed run per series (its first value) before its timed runs, none per point."""
    from partival.validate import cases
    from partival.validate import workprecision as wpm

    s = cases.load("mass_spring.harmonic", quick=True)
    wp = s.workprecision
    assert len(wp["series"]) >= 2
    calls, real = [], wpm.simulate
    monkeypatch.setattr(wpm, "_WARM", set())
    monkeypatch.setattr(wpm, "simulate", lambda sc, *a, **k: calls.append(sc) or real(sc, *a, **k))
    rows = wpm.workprecision(s, engines=["reference"])
    n_series, n_values = len(wp["series"]), len(wp["values"])
    assert len(rows) == n_series * n_values
    assert len(calls) == n_series * (1 + n_values * wp["repeats"])
    first = [c for c in calls if c.time["dt"] == wp["values"][0]]
    assert len(first) == n_series * (1 + wp["repeats"])  # each series' warm-up is at its first value


def test_workprecision_prepares_each_point_before_its_timed_runs(monkeypatch):
    """Each point's pre-flight runs (and is remembered) in the process before its timed runs,
    and an engine with a `prepare` (code generated per grid: lbmpy) builds the point's scene
    after the warm-up: no timed run pays for either."""
    import dataclasses

    from partival.validate import adapters, cases
    from partival.validate import workprecision as wpm

    s = cases.load("mass_spring.harmonic", quick=True)
    events, real = [], wpm.simulate
    ref = adapters.get("reference")
    monkeypatch.setitem(adapters.ENGINES, "reference", dataclasses.replace(
        ref, prepare=lambda sc: events.append(("prepare", sc.time["dt"]))))
    monkeypatch.setattr(wpm, "_WARM", set())
    monkeypatch.setattr(wpm, "simulate", lambda sc, *a, **k: events.append(("run", sc.time["dt"])) or real(sc, *a, **k))
    real_vet = wpm.vet
    monkeypatch.setattr(wpm, "vet", lambda sc, *a: events.append(("vet", sc.time["dt"])) or real_vet(sc, *a))
    wp = s.workprecision
    s = s.override({"workprecision.series": wp["series"][:1]})
    wpm.workprecision(s, engines=["reference"])
    v, r = wp["values"], wp["repeats"]
    assert events == [("run", v[0])] + [e for x in v for e in [("vet", x), ("prepare", x)] + [("run", x)] * r]


def test_workprecision_times_the_same_physics_once_across_cases(tmp_path, monkeypatch):
    """Two cases that run the same scene (and judge it, here by the same quantity) time it once:
    the second answers its points from the first's kept timed runs and says so (timed_in);
    its errors are its own judge's on the kept trajectory."""
    import shutil

    from partival.validate import cases
    from partival.validate import workprecision as wpm

    twin = tmp_path / "harmonic_twin.toml"
    shutil.copy(cases.resolve("mass_spring.harmonic"), twin)
    a = cases.load("mass_spring.harmonic", quick=True)
    b = cases.load(str(twin), quick=True)
    assert a.id != b.id
    monkeypatch.setenv("PARTIVAL_TRAJECTORIES", str(tmp_path / "traj"))
    monkeypatch.setattr(wpm, "_WARM", set())
    first = wpm.workprecision(a, engines=["reference"])
    calls, real = [], wpm.simulate
    monkeypatch.setattr(wpm, "simulate", lambda sc, *x, **k: calls.append(sc) or real(sc, *x, **k))
    second = wpm.workprecision(b, engines=["reference"])
    assert calls == [], "no run of the twin: every point's timed runs come from the store"
    assert [r["timed_in"] for r in first] == [a.id] * len(first)
    assert [r["timed_in"] for r in second] == [a.id] * len(second)
    for p, q in zip(first, second):
        assert q["case"] == b.id and (q["median_s"], q["min_s"]) == (p["median_s"], p["min_s"])
        assert q["error"] == p["error"]  # the same quantity on the same trajectory
    import time
    monkeypatch.setenv("PARTIVAL_TRAJECTORIES_SINCE", repr(time.time() + 1))  # --force: re-timed
    third = wpm.workprecision(b, engines=["reference"])
    assert len(calls) > 0 and {r["timed_in"] for r in third} == {b.id}
    monkeypatch.delenv("PARTIVAL_TRAJECTORIES_SINCE")
    monkeypatch.setenv("PARTIVAL_TRAJECTORIES", str(tmp_path / "other"))  # no store: timed again
    n = len(calls)
    fourth = wpm.workprecision(b, engines=["reference"])
    assert len(calls) > n and {r["timed_in"] for r in fourth} == {b.id}


def _write_png(path, text):
    path.write_text(text)


def _broken(path):
    raise ValueError("no data")


def test_figures_are_drawn_in_parallel_after_the_pages_and_only_when_changed(tmp_path, capsys):
    """Deferred figures are drawn by forked workers; each gets its key file once drawn, a broken
    one is reported without a key (drawn again next time), an unchanged one is not drawn again."""
    from functools import partial

    from partival.validate import report as R

    pngs = [tmp_path / f"f{i}.png" for i in range(3)]
    R._DRAWS.update(defer=True, todo=[])
    try:
        for i, png in enumerate(pngs):
            R._figure(partial(_write_png, png, f"figure {i}"), png, "test", i)
        R._figure(partial(_broken, tmp_path / "bad.png"), tmp_path / "bad.png", "test", "bad")
        assert not any(p.exists() for p in pngs), "nothing is drawn while the pages are written"
    finally:
        R._DRAWS["defer"] = False
    assert R._draw_figures(2) == 4
    assert [p.read_text() for p in pngs] == ["figure 0", "figure 1", "figure 2"]
    assert all(p.with_name(f".{p.name}.key").is_file() for p in pngs)
    assert not (tmp_path / ".bad.png.key").exists()
    assert "bad.png failed: ValueError: no data" in capsys.readouterr().err
    R._DRAWS.update(defer=True, todo=[])
    try:
        R._figure(partial(_write_png, pngs[0], "again"), pngs[0], "test", 0)  # same rows: not redrawn
        R._figure(partial(_write_png, pngs[1], "changed"), pngs[1], "test", "new rows")
    finally:
        R._DRAWS["defer"] = False
    assert R._draw_figures(2) == 1
    assert [p.read_text() for p in pngs[:2]] == ["figure 0", "changed"]


def _starts_late(flag, worker):
    """A figure worker's initializer: the first worker starts at once, the others 1.5 s later
    (the first draws every figure meanwhile)."""
    import os
    import time
    try:
        os.close(os.open(flag, os.O_CREAT | os.O_EXCL))
    except FileExistsError:
        time.sleep(1.5)
    worker()


def test_a_figure_worker_still_starting_when_the_figures_are_done_ends_with_the_pool(tmp_path, monkeypatch):
    """The pool ends on its sentinels, not by SIGTERM: under a parent whose SIGTERM handler only
    notes the signal (as a library's or partival's own may), a worker forked by `with Pool` that
    was still starting when the figures were drawn lost the pool's SIGTERM and waited on the
    task queue's lock for ever (a fresh-clone make test hung here); it now reads its sentinel."""
    import signal
    from functools import partial

    from partival.validate import interrupt
    from partival.validate import report as R

    def late():
        raise AssertionError("the figure pool did not end within 30 s")  # not TimeoutError: join swallows OSErrors
    monkeypatch.setattr(interrupt, "worker", partial(_starts_late, str(tmp_path / "first"), interrupt.worker))
    pngs = [tmp_path / "f0.png", tmp_path / "f1.png"]  # two: one figure is drawn without a pool
    R._DRAWS.update(defer=True, todo=[])
    try:
        for i, png in enumerate(pngs):
            R._figure(partial(_write_png, png, f"figure {i}"), png, "test", i)
    finally:
        R._DRAWS["defer"] = False
    old = signal.signal(signal.SIGTERM, lambda signum, frame: None)
    alarm = signal.signal(signal.SIGALRM, lambda signum, frame: late())
    signal.alarm(30)
    try:
        assert R._draw_figures(2) == 2
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, alarm)
        signal.signal(signal.SIGTERM, old)
    assert [p.read_text() for p in pngs] == ["figure 0", "figure 1"]


def test_a_figure_is_not_redrawn_when_only_its_rows_provenance_changed(tmp_path):
    """Rows answered from the store carry reused/revision/computed_at: the same figure."""
    from functools import partial

    from partival.validate import report as R

    png = tmp_path / "f.png"
    row = dict(case="c", error=0.1)
    R._figure(partial(_write_png, png, "first"), png, "test", [row])
    R._figure(partial(_write_png, png, "again"), png, "test",
              [dict(row, reused=True, revision="abc", computed_at="2026-12-17T00:00:00Z")])
    assert png.read_text() == "first"
    R._figure(partial(_write_png, png, "changed"), png, "test", [dict(row, error=0.2)])
    assert png.read_text() == "changed"


def test_force_answers_only_with_what_this_run_kept(tmp_path, monkeypatch):
    """--force: the trajectory store (the checks' runs, the kept timed runs, the judges) answers
    only with what this run wrote, so every engine run and every timing is made again."""
    import os

    from partival.validate import cache
    from partival.validate.session import Session

    with Session(store=Store(tmp_path / "s"), force=True, trajectories=True) as s:
        since = s.env["PARTIVAL_TRAJECTORIES_SINCE"]
    with Session(store=Store(tmp_path / "s"), reuse=True, trajectories=True) as s:
        assert "PARTIVAL_TRAJECTORIES_SINCE" not in s.env
    monkeypatch.setenv("PARTIVAL_TRAJECTORIES", str(tmp_path / "t"))
    cache.save_trajectory("old", {"made": "before"})
    old = tmp_path / "t" / "old.pkl"
    os.utime(old, (float(since) - 10, float(since) - 10))
    assert cache.load_trajectory("old") == {"made": "before"}
    monkeypatch.setenv("PARTIVAL_TRAJECTORIES_SINCE", since)
    assert cache.load_trajectory("old") is None
    cache.save_trajectory("new", {"made": "now"})
    assert cache.load_trajectory("new") == {"made": "now"}


def test_a_benchmarks_compilation_runs_untimed_beside_the_checks_unless_the_store_answers_it(tmp_path):
    """A full benchmark that declares `warm` (what it compiles) gets an untimed task in the parallel
    phase (lane 0), before its timed slot (lane 1, alone with the machine); none when the store
    holds the benchmark's result, which then is not run at all."""
    from partival.validate.cache import Cache
    from partival.validate.report import _timing
    from partival.validate.report.plan import bench_task

    class S:
        cache, np = None, 1

    def warm_labels(session):
        phases = _timing(session, {}, {}, ["lattice_gas", "peridynamics"], False, [])
        untimed = [p for p in phases if p.lane == 0]
        assert all(p.lane == 1 for p in phases if p not in untimed)
        return [next(plan).__getitem__(0).label for p in untimed for plan in p.plans]

    assert warm_labels(S()) == ["bench lattice_gas (compile)"]  # peridynamics declares none
    assert not [p for p in _timing(S(), {}, {}, ["lattice_gas"], True, []) if p.lane == 0 and p.plans]  # quick
    s = S()
    s.cache = Cache(tmp_path / "cache", "r1", False)
    task = bench_task("lattice_gas", False, s)
    s.cache.keep(task, dict(ok=True, value={}, wall_s=1.0))
    assert warm_labels(s) == []


def test_the_timing_option_reaches_the_phases_and_the_pages(tmp_path, monkeypatch):
    """--timing beside runs the timed work beside the checks and the pages say so (a local name
    once shadowed the option: every report then ran 'alone' and failed writing its notes)."""
    import partival.validate.report as R
    seen = []
    real = R.run_phases

    def spy(session, phases, beside):
        seen.append(beside)
        return real(session, phases, beside)
    monkeypatch.setattr(R, "run_phases", spy)
    out = tmp_path / "rep"
    assert build(out=out, quick=True, only=["mass_spring.harmonic"], store=Store(tmp_path / "runs"),
                 jobs=2, timing="beside") == 0
    assert seen == [True]
    assert "on a worker kept for them" in (out / "index.html").read_text()
