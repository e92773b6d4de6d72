"""Hostile input, round two (issue 32, section 4): every kind of work has a budget. A study
(work-precision, convergence, stability scan, cost route) estimates its total steps before its
first run and is refused above the study budget naming the key that drives it; a bisection
cannot ask for more than float64 resolves; the memory estimate of every method counts every key
that drives an allocation (SPH's h_factor, DEM's neighbour reach, an RLE pattern's size) and
the budget respects the process's own memory limit. Each row runs the real command line in a
child process capped in address space, so that a refusal that came too late fails the test."""
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CAP = 4 * 2**30  # numba reserves address space; 4 GiB is far below what the bad inputs ask for


def _cap_memory():
    import resource
    resource.setrlimit(resource.RLIMIT_AS, (CAP, CAP))


def cli(*args, env=None, store=None, timeout=300):
    """The command line in a child process, 1 GiB memory budget unless env says otherwise
    (an empty PARTIVAL_MEMORY_BUDGET: the default budget, under the child's 4 GiB cap)."""
    e = dict(os.environ, PARTIVAL_MEMORY_BUDGET="1G", PYTHONPATH=str(ROOT))
    e.update(env or {})
    cmd = [sys.executable, "-m", "partival", *args]
    if store is not None:
        cmd += ["--store", str(store)]
    return subprocess.run(cmd, cwd=ROOT, env=e, capture_output=True, text=True, timeout=timeout,
                          preexec_fn=_cap_memory)


SAMPLES = ["--set", "time.sample_every=100000000"]
# (arguments, environment, the key the message must name, a word it must contain)
REFUSED = [
    (["stability", "cases/mass_spring/chain.toml", "--set", "stability.0.rtol=1e-300"], {},
     "stability.0.rtol", "smallest allowed rtol is 2.66e-15"),
    (["stability", "cases/mass_spring/chain.toml", "--set", "stability.0.rtol=1e-17"], {},
     "stability.0.rtol", "smallest allowed"),
    (["stability", "mass_spring.chain", "--set", "stability.1.rtol=1e-10"], {"PARTIVAL_STUDY_BUDGET": "1e5"},
     "stability.1.rtol", "study budget"),
    (["workprecision", "mass_spring.harmonic", "--set", "workprecision.repeats=1000000"], {},
     "workprecision.repeats", "study budget"),
    (["workprecision", "mass_spring.harmonic", "--quick", "--set", "workprecision.repeats=1000000"], {},
     "workprecision.repeats", "study budget"),
    (["workprecision", "mass_spring.harmonic", "--quick", "--set", "workprecision.values=[1e-7, 2e-7]",
      *SAMPLES], {}, "workprecision.values", "study budget"),
    (["converge", "mass_spring.harmonic", "--set", "convergence.0.values=[9e-9, 1e-8]", *SAMPLES], {},
     "convergence.0.values", "study budget"),
    (["cost", "cantilever", "--route", "beam.dynamics"], {"PARTIVAL_STUDY_BUDGET": "1e6"},
     "route beam.dynamics", "study budget"),
    (["workprecision", "mass_spring.harmonic"], {"PARTIVAL_STUDY_BUDGET": "lots"},
     "PARTIVAL_STUDY_BUDGET", "expected a number"),
    (["run", "sph.hydrostatic", "--quick", "--engine", "reference", "--set", "geometry.h_factor=50"], {},
     "geometry.h_factor", "memory budget"),
    # no PARTIVAL_MEMORY_BUDGET: the default budget is what the child's 4 GiB cap leaves
    (["run", "sph.hydrostatic", "--quick", "--engine", "reference", "--set", "geometry.h_factor=50"],
     {"PARTIVAL_MEMORY_BUDGET": ""}, "geometry.h_factor", "memory limit"),
    (["run", "automata.gosper_gun", "--set", "initial.pattern=rle", "--set", "initial.rle=1000000000o!"], {},
     "initial.rle", "larger than the 64 x 64 lattice"),
    (["run", "automata.gosper_gun", "--set", "initial.pattern=rle", "--set", "initial.rle=o1000000000$o!"], {},
     "initial.rle", "1000000001 rows"),
    (["run", "dem.pour", "--set", "time.skin=30"], {}, "time.skin", "memory budget"),
]


@pytest.mark.parametrize("args,env,key,word", REFUSED, ids=[" ".join(r[0][:2] + r[0][-1:]) for r in REFUSED])
def test_refused_with_exit_2_naming_the_key(args, env, key, word, tmp_path):
    r = cli(*args, env=env, store=tmp_path / "store")
    out = r.stdout + r.stderr
    assert r.returncode == 2, (r.returncode, out[-2000:])
    assert "Traceback" not in out and "MemoryError" not in out, out[-2000:]
    assert key in r.stderr and word in r.stderr, r.stderr
    assert not list((tmp_path / "store").glob("*.jsonl")) or all(
        '"status": "pass"' not in p.read_text() for p in (tmp_path / "store").glob("*.jsonl"))


def test_bisection_at_the_float_floor_ends(tmp_path):
    """An rtol just above the floor: the bisection ends, after no more probes than it promised."""
    from partival.validate.stability import probes_of
    r = cli("stability", "mass_spring.chain", "--json", "--set", "stability.0.rtol=3e-15",
            store=tmp_path / "s", timeout=600)
    assert r.returncode in (0, 1) and "Traceback" not in r.stderr, r.stderr[-2000:]
    row = json.loads(r.stdout.splitlines()[0])
    assert row["bracketed"] and len(row["probes"]) <= probes_of(dict(bracket=[0.5, 1.5], rtol=3e-15)), row
    assert row["unstable_above"] - row["stable_below"] <= 3e-15 * row["theory"] * 2, row


def test_progress_on_stderr_leaves_json_stdout_clean(tmp_path):
    r = cli("converge", "mass_spring.harmonic", "--quick", "--json", env={"PARTIVAL_PROGRESS": "1"},
            store=tmp_path / "s")
    assert r.returncode == 0, r.stderr[-2000:]
    rows = [json.loads(line) for line in r.stdout.splitlines()]
    assert len(rows) == 4 and all(row["passed"] for row in rows), rows
    assert "mass_spring.harmonic convergence" in r.stderr and "16/16" in r.stderr, r.stderr[-2000:]


def test_rle_extent_is_read_without_decoding():
    """The size of an RLE pattern comes from its run counts: a 1e9-cell run allocates nothing."""
    import tracemalloc
    from partival.reference.automata import patterns as P
    tracemalloc.start()
    with pytest.raises(P.PatternError, match="larger than"):
        P.parse_rle("x = 1000000000, y = 1\n1000000000o!", fit=(64, 64))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 2**20, peak
    assert P.rle_extent("bo$2bo$3o!") == (3, 3) and P.rle_extent("o3$o!") == (4, 1)
    for name, text in P.NAMED.items():
        cells = P.parse_rle(text)
        assert cells.shape == P.rle_extent(text) and np_equal(P.parse_rle(P.to_rle(cells)), cells), name


def np_equal(a, b):
    import numpy as np
    return np.array_equal(a, b)


def test_study_estimate_of_the_shipped_studies_fits_the_budget():
    """Every full-mode study of every case (the quick modes are cheaper) passes the study budget,
    with a margin: the largest (beam.dynamics' work-precision) is ~2.4e7 steps of the 1e9."""
    import shipped
    from partival.reference import preflight
    from partival.validate import cases
    import partival.validate.runner as R
    from partival.validate.convergence import converge_plan
    from partival.validate.stability import stability_plan
    from partival.validate.workprecision import workprecision_plan
    totals = []
    spy = lambda path, keys, runs, what: totals.append(preflight.study_steps(runs)) or 0.0  # noqa: E731
    orig, R.check_study = R.check_study, spy
    try:
        for cid in cases.discover():
            s = shipped.load(cid)  # the full mode, loaded once a process (tests/shipped.py)
            for plan in (workprecision_plan(s), converge_plan(s), stability_plan(s)):
                try:
                    next(plan)
                except StopIteration:
                    pass
    finally:
        R.check_study = orig
    assert len(totals) > 50 and max(totals) <= preflight.study_budget() / 10, sorted(totals)[-5:]


# one case per method at a size whose arrays dominate the process: the estimate must cover the
# peak (a refusal never comes too late) and stay within a few times it (legitimate work passes)
MEASURED = [
    ("mass_spring.chain", ["geometry.n=200000", "time.t_end=0.5"]),
    ("beam.cantilever", ["geometry.rows=48", "geometry.fea_cells=8", "geometry.fea_cells_ref=8"]),
    ("peridynamics.wave", ["geometry.count=[0, 16, 16]", "time.t_end=2e-7"]),
    ("automata.soup_torus", ["geometry.nx=4096", "geometry.ny=4096", "time.steps=4", "time.sample_every=4"]),
    ("dem.pour", ["geometry.n=40000", "time.t_end=1e-4", "time.sample_every=10",
                  "geometry.box_hi=[0.06, 0.06, 0.08]"]),
    ("md.nve_energy", ["geometry.cells=16", "time.t_end=0.05", "time.sample_every=2"]),
    ("lbm.couette", ["geometry.dx=0.002", "geometry.nx=1000", "time.t_viscous=0", "time.steps=4",
                     "time.steady_tol=0"]),
    ("lbm.couette", ["geometry.dx=0.004", "geometry.nx=500", "time.t_viscous=0", "time.steps=40",
                     "time.sample_every=2", "time.steady_tol=0"]),  # the kept samples
    ("mpm.bar", ["geometry.dx=0.002", "time.t_end=0.01"]),
    ("lattice_gas.couette_fhp1", ["geometry.nx=1024", "geometry.ny=512", "time.steps=20", "time.warmup=0",
                                  "time.sample_every=10"]),
    ("sph.hydrostatic", ["geometry.dx=0.005", "time.t_end=0.001"]),
]
MEASURE = """
import json, sys, tracemalloc
from partival.reference.scene import parse_set
from partival.validate import adapters, cases
from partival.validate.adapters.reference import resources
s = cases.load(sys.argv[1], dict(parse_set(a) for a in sys.argv[2:]), False)
engine = adapters.get("reference")
engine.run(s)  # compiles; the measured run is the second
status = lambda f: next(float(l.split()[1]) * 1024 for l in open("/proc/self/status") if l.startswith(f + ":"))
open("/proc/self/clear_refs", "w").write("5")
base = status("VmRSS")
tracemalloc.start()
engine.run(s)
traced = tracemalloc.get_traced_memory()[1]
print(json.dumps(dict(estimate=resources(s).bytes, peak=max(traced, status("VmHWM") - base))))
"""


@pytest.mark.parametrize("case,sets", MEASURED, ids=[f"{c}-{i}" for i, (c, _) in enumerate(MEASURED)])
def test_memory_estimate_bounds_the_measured_peak(case, sets):
    r = subprocess.run([sys.executable, "-c", MEASURE, case, *sets], cwd=ROOT, capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=str(ROOT)), timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    got = json.loads(r.stdout.splitlines()[-1])
    ratio = got["estimate"] / got["peak"]
    assert 1.0 <= ratio <= 4.0 and math.isfinite(ratio), (case, got, ratio)
