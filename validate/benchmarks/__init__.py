"""Benchmarks: throughput measured in one run, reference beside peers and the machine.

A benchmark module registers `@benchmark(name, title)` on `fn(quick: bool) -> dict` returning
{"columns": [...], "rows": [dict, ...], "notes": [str, ...]} and optionally "plot":
{x, y, group, xlabel, ylabel, loglog}, which the report draws from the rows. Benchmarks are never timed tests: tests may run them in quick
mode only to check that they work, never to assert a time. `partival bench` runs them and
the report shows their tables on reports/benchmarks.html.
"""
from __future__ import annotations

from ..registry import Registry

BENCHMARKS = Registry("benchmark", "validate.benchmarks")


def benchmark(name: str, title: str):
    def deco(fn):
        fn.title = title
        BENCHMARKS[name] = fn
        return fn
    return deco
