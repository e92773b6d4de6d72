"""Benchmarks: throughput measured in one run, reference beside peers and the machine.

A benchmark module registers `@benchmark(name, title[, alone, warm])` on `fn(quick: bool) -> dict` returning
{"columns": [...], "rows": [dict, ...], "notes": [str, ...]} and optionally "plot":
{x, y, group, xlabel, ylabel, loglog}, which the report draws from the rows. Benchmarks are never timed tests: tests may run them in quick
mode only to check that they work, never to assert a time. `partival bench` runs them and
the report shows their tables on reports/benchmarks.html.

A ratio's key names its direction: `A_over_B` is A's throughput over B's (time of B over time of
A: above 1, A is faster), `over_B` the row's own engine over B, `reference_over_this` the
reference over the row's engine, and a peer ratio is the reference over the peer, so that above
1 always reads "the reference is faster"; `cpu_` marks one from CPU seconds. A fraction of a bound
names the bound: `fraction_of_ceiling`, `of_roofline`. Keys named before this rule stay in the
rows (the --json output is a contract: keys are added, never renamed) as ALIASES of the key that
states them; the report shows the directed keys only (tests/test_benchmark_ratios.py).
"""
from __future__ import annotations

from partival.reference.effects import claim, origin
from ..registry import Registry

BENCHMARKS = Registry("benchmark", "partival.validate.benchmarks")

# old key -> the directed key of the same row that supersedes it; run_benchmarks adds the directed
# key beside each old one that holds the same value (all but INVERSE, which sph.py computes)
ALIASES = {
    "ratio_to_reference": "reference_over_this",  # sph: the inverse (this engine over the reference)
    "cpu_ratio_to_reference": "cpu_reference_over_this",  # sph: the inverse, from CPU seconds
    "ratio": "reference_over_taichi",  # mpm (which writes both)
    "ratio_to_lammps": "over_lammps",  # peridynamics
    "vs_best_lbmpy": "over_best_lbmpy",  # lbm, lbm3d
    "vs_best_lbmpy_cpu": "cpu_over_best_lbmpy",  # lbm, lbm3d
    "speedup_vs_lut": "over_lut",  # lattice_gas: the bit-sliced engine over the look-up table
    "best_fraction": "best_fraction_of_ceiling",  # lattice_gas
    "cpu_fraction": "cpu_fraction_of_ceiling",  # lattice_gas
    "speedup": "np2_over_np1",  # lammps_ranks: LAMMPS on 2 MPI ranks over 1
}
INVERSE = {"ratio_to_reference", "cpu_ratio_to_reference"}


def directed(res: dict) -> dict:
    """res with the directed key of each same-value old key of its columns added before it (in
    the columns and in every row that has the old key)."""
    cols = []
    for c in res["columns"]:
        new = ALIASES.get(c)
        if new is not None and c not in INVERSE and new not in res["columns"]:
            cols.append(new)
            for r in res["rows"]:
                if c in r:
                    r.setdefault(new, r[c])
        cols.append(c)
    return dict(res, columns=cols)


def is_ratio(key: str) -> bool:
    """Whether a row key is a ratio between two throughputs: directed (`A_over_B`, `over_B`) or an alias."""
    return key in ALIASES or "_over_" in key or key.startswith("over_") or "ratio" in key


def shown_columns(columns) -> list[str]:
    """The columns a report page shows: the aliases left out where their directed key is there."""
    return [c for c in columns if not (c in ALIASES and ALIASES[c] in columns)]


def benchmark(name: str, title: str, alone: bool = False, warm=None):
    """alone: the benchmark uses more than one core at once (threads, MPI ranks), so the report
    runs it with every other worker idle, after everything else. warm: a function of no
    arguments that builds what the timed runs run and nothing else (numba compiles to its disk
    cache), so that the report does it in the parallel phase and not in the benchmark's slot,
    where the whole machine waits for it; it measures nothing (the benchmark warms up anyway)."""
    def deco(fn):
        fn.title, fn.alone, fn.warm = title, alone, warm
        claim(BENCHMARKS, name, fn, "benchmark", origin(fn))
        return fn
    return deco


def run_benchmarks(names=None, quick=False) -> list[dict]:
    """Run benchmarks; one row each: name, title, columns, rows, notes (or status error)."""
    BENCHMARKS.load()
    out = []
    for name in names or sorted(BENCHMARKS):
        fn = BENCHMARKS.get_fn(name)
        try:
            res = directed(fn(quick))
            out.append(dict(name=name, title=fn.title, status="pass", columns=res["columns"],
                            rows=res["rows"], notes=res.get("notes", []), quick=quick,
                            **({"plot": res["plot"]} if "plot" in res else {})))
        except Exception as e:  # one failing benchmark never stops the others
            out.append(dict(name=name, title=fn.title, status="error", columns=[], rows=[],
                            notes=[], error=f"{type(e).__name__}: {e}", reason=f"{type(e).__name__}: {e}",
                            quick=quick))
    return out

