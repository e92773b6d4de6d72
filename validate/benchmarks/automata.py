"""Computing automata throughput (chapter 10.3.3: a CA is "an extreme form of a SIMD parallel
computer ... memory cycling through a look-up table"): cell updates per second of Life on a
4096^2 torus from a random soup, the reference's bit-packed kernel against lifelib and Golly's
bgolly (QuickLife) on one thread, beside the same-run memory-copy ceiling; and the extreme-SIMD
table: Life, the billiard-ball and HPP Margolus rules and the lattice gases side by side.

Ceiling: the STREAM-style copy of partival.validate.benchmarks.lattice_gas.bandwidth (the same function:
1 GiB, best of 9, bytes = read + write). A bit-packed Life cell update moves 1 bit in and 1 bit
out: 0.25 bytes (the two ghost words a row of partival.reference.automata.bitpack, 2 in 66 words at
4096 columns, are not counted); fraction of the ceiling = 0.25 B x rate / copy bandwidth. The
4096^2 lattice (2 MiB a buffer) sits in the caches, so a fraction above 1 is possible: that
ceiling is no bound there. The bound of every size (1024^2 in L2, 4096^2 in L3, 16384^2 beyond
the caches; fraction_of_bound, named by bound) is the tighter of the copy bandwidth of the level
the working set fits in, measured by a copy of the same size, and the instruction bound of the
kernel's operations a word (partival.validate.benchmarks.roofline).

Peers, timed as they are used: lifelib advances the soup on its plane (the soup's edges spread
a little; its rate counts the torus's 4096^2 cells a generation, as for the others); bgolly runs
B3/S23:T4096,4096 with QuickLife, its rate from the difference of two runs (G1 and G2
generations) so that reading the 12 MB RLE file cancels. The bit-packed states are asserted
equal to the look-up table's on a 512^2 soup before timing (the cases check the peers cell for
cell).
"""
from __future__ import annotations

import os
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from partival.reference import automata as A
from partival.reference import scene as S

from partival.reference.automata import engine as E
from partival.reference.automata import lut as L
from partival.reference.automata import patterns as P
from . import benchmark
from .lattice_gas import BOUND_COLUMNS, bandwidth
from .lattice_gas import measure as lattice_gas_rows
from .roofline import Machine

LARGE = 16384  # Life beyond the caches: 32 MiB a buffer

BYTES_PER_CELL = 0.25  # 1 bit read + 1 bit written


def _scene(rule, n, impl="bitpacked"):
    raw = {"case": {"method": "automata", "title": "bench"}, "geometry": {"nx": n, "ny": n},
           "initial": {"pattern": "soup", "density": 0.5, "seed": 1},
           "time": {"steps": 1, "implementation": impl}, "effects": {"rule": {"model": rule}}}
    return S.from_dict(raw, f"<bench {rule} {n}>")


def _timed(fn, repeats):
    """(median, min) wall seconds of fn() after one warm-up call."""
    fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), float(np.min(ts))


def check_identity():
    """The bit-packed kernel (1 and 2 threads) equals the look-up table on a 512^2 soup."""
    system = A.System(_scene("life", 512))
    cells = P.soup((512, 512), 0.5, np.random.default_rng(3))
    ref = cells.copy()
    for _ in range(64):
        ref = L.moore_step(ref, system.table)
    for th in (1, 2):
        eng = E.BitEngine(system, cells.copy(), threads=th)
        eng.advance(64)
        assert np.array_equal(eng.state()[0], ref), f"bit-packed ({th} threads) differs from the table"
    return True


def life_rows(n, gens, threads, repeats, lut=True, blockings=(None,), machine=None):
    """Bit-packed rows at n^2 for each thread count and blocking (None: a sweep a generation;
    (band rows, depth): temporal blocking, bitpack.run_serial, asserted equal to the plain
    generations first), each with its working set (both buffers; blocked: the tiles) and,
    when lut, the look-up table's at min(n, 1024)^2."""
    from partival.reference.automata import bitpack as K

    system = A.System(_scene("life", n))
    cells = P.soup((n, n), 0.5, np.random.default_rng(1))
    rows = []
    for th in threads:
        for bl in blockings:
            eng = E.BitEngine(system, cells.copy(), threads=th, blocking=bl)
            row = dict(model="Life B3/S23", engine="reference bit-packed (numba)", size=f"{n}^2", threads=th,
                       bytes_per_cell=BYTES_PER_CELL, kernel="life",
                       working_set_MiB=(eng.a.nbytes + eng.b.nbytes) / 2 ** 20)
            g = gens
            if bl:
                plain = E.BitEngine(system, cells.copy(), threads=th, blocking=None)
                plain.advance(bl[1] + 3)
                eng.advance(bl[1] + 3)
                assert np.array_equal(plain.a, eng.a), f"temporal blocking ({th} threads) differs at {n}^2"
                del plain
                g = -(-gens // bl[1]) * bl[1]  # whole passes
                tiles = K.tiles_nbytes(eng.a.shape[1] - 2, *bl, eng.special, th)
                row.update(engine="reference bit-packed, temporal blocking (numba)", working_set_MiB=tiles / 2 ** 20,
                           blocking=f"{bl[0]} rows x {bl[1]} generations a pass", sweeps_per_pass=bl[1])
            if machine is not None:  # the bound's copy sampled before the timing, again after it
                machine.sample(row["working_set_MiB"] * 2 ** 20, th)
            med, best = _timed(lambda: eng.advance(g), repeats)
            rows.append(dict(row, cell_updates_per_s=n * n * g / med, best_per_s=n * n * g / best))
    if not lut:
        return rows, cells
    small = min(n, 1024)
    c = P.soup((small, small), 0.5, np.random.default_rng(1))
    med, best = _timed(lambda: L.moore_step(c, system.table), 1)
    rows.append(dict(model="Life B3/S23", engine="reference look-up table (numpy)", size=f"{small}^2",
                     threads=1, cell_updates_per_s=small * small / med, best_per_s=small * small / best,
                     bytes_per_cell=None))
    return rows, cells


def _lifelib_child(cells, gens, repeats):
    """Wall times of `repeats` advances by `gens`, each on a fresh lifetree: hashlife memoises,
    so advancing the same pattern twice in one tree would time a table look-up."""
    from ..adapters.lifelib_engine import load_rules

    sess = load_rules("b3s23")
    ys, xs = np.nonzero(cells)
    coords = np.stack([xs, ys], 1).astype(np.int64)
    ts = []
    for _ in range(repeats + 1):  # the first one warms up
        lt = sess.lifetree(memory=4000)
        pat = lt.pattern("", "b3s23")
        pat[coords] = np.ones(len(xs), np.uint64)
        t0 = time.perf_counter()
        q = pat.advance(gens)
        q.population  # force the evaluation
        ts.append(time.perf_counter() - t0)
    return ts[1:]


def lifelib_row(cells, gens, repeats):
    from ..adapters import lifelib_engine
    from ..adapters.child import run_isolated

    n = cells.shape[0]
    row = dict(model="Life B3/S23", engine="lifelib (plane)", size=f"{n}^2", threads=1, bytes_per_cell=None)
    reason = lifelib_engine.available() or lifelib_engine.missing_compiler("b3s23")
    if reason:
        return dict(row, status=f"n/a: {reason}")
    ts = run_isolated(_lifelib_child, cells, gens, repeats)
    return dict(row, cell_updates_per_s=n * n * gens / float(np.median(ts)), best_per_s=n * n * gens / min(ts))


def golly_row(cells, g1, g2):
    from ..adapters import golly

    n = cells.shape[0]
    row = dict(model="Life B3/S23", engine="bgolly QuickLife (torus)", size=f"{n}^2", threads=1,
               bytes_per_cell=None)
    if not golly.bgolly():
        return dict(row, status="n/a: bgolly not found (Debian package golly)")
    with tempfile.TemporaryDirectory(prefix="partival-bench-") as d:
        f = Path(d) / "soup.rle"
        golly.write_input(f, cells, f"B3/S23:T{n},{n}", (-n // 2, -n // 2))
        walls = {}
        for g in (g1, g2):
            t0 = time.perf_counter()
            subprocess.run([golly.bgolly(), "-a", "QuickLife", "-m", str(g), "-q", "-q", str(f)],
                           capture_output=True, check=True, timeout=1800)
            walls[g] = time.perf_counter() - t0
    dt = max(walls[g2] - walls[g1], 1e-9)
    return dict(row, cell_updates_per_s=n * n * (g2 - g1) / dt, best_per_s=None,
                status=f"{g1} and {g2} generations: {walls[g1]:.2f} s and {walls[g2]:.2f} s")


def margolus_rows(n, steps):
    rows = []
    for rule, name in (("bbm", "billiard-ball (Margolus)"), ("hpp", "HPP as a Margolus rule")):
        sc = _scene(rule, n, "lut")
        system = A.System(sc)
        cells = A.initial_cells(sc, system)[0]
        eng = E.LutEngine(system, cells)
        med, best = _timed(lambda: eng.advance(steps), 1)
        rows.append(dict(model=name, engine="reference look-up table (numpy)", size=f"{n}^2", threads=1,
                         cell_updates_per_s=n * n * steps / med, best_per_s=n * n * steps / best,
                         bytes_per_cell=None))
    return rows


def compile_kernels() -> None:
    """Compile what the benchmark runs (numba, to its disk cache) on a 512^2 soup: the bit-packed
    Life kernels on 1 and 2 threads, plain and temporally blocked, and the lattice gases'
    one-thread sweeps with the copies (lattice_gas.compile_kernels). Measures nothing."""
    from .lattice_gas import compile_kernels as lattice_gas_kernels

    check_identity()
    system = A.System(_scene("life", 512))
    cells = P.soup((512, 512), 0.5, np.random.default_rng(1))
    for th in [t for t in (1, 2) if t <= (os.cpu_count() or 1)]:
        E.BitEngine(system, cells.copy(), threads=th, blocking=(16, 4)).advance(8)
    lattice_gas_kernels(threads=(1,), blocked=False)


@benchmark("automata", "Computing automata: Life against lifelib and Golly, the extreme-SIMD table",
           alone=True, warm=compile_kernels)
def automata_benchmark(quick: bool) -> dict:
    threads = [t for t in (1, 2) if t <= (os.cpu_count() or 1)]
    check_identity()
    n = 1024 if quick else 4096
    gens = 64 if quick else 400
    bw = {t: bandwidth(t, 64 if quick else 1024) for t in threads}
    machine = Machine(quick)
    rows, cells = life_rows(n, gens, threads, 3 if quick else 5, machine=machine)
    if not quick:  # in the caches (L2 / L3) and beyond them: every size its own bound
        from partival.reference.automata.bitpack import BLOCKING

        rows += life_rows(1024, int(n * n * gens / 1024 ** 2), threads, 5, lut=False, machine=machine)[0]
        rows += life_rows(LARGE, max(4, int(n * n * gens / LARGE ** 2)), threads, 5, lut=False,
                          blockings=(None, BLOCKING), machine=machine)[0]
    rows.append(lifelib_row(cells, 16 if quick else 64, 1 if quick else 3))
    rows.append(golly_row(cells, 5 if quick else 20, 25 if quick else 120))
    rows += margolus_rows(256 if quick else 1024, 4 if quick else 16)
    for r in (lattice_gas_rows("hpp", 1024, threads[:1], True, machine)
              + lattice_gas_rows("fhp1", 1024, threads[:1], True, machine)):
        rows.append(dict(model=f"lattice gas {r['model'].upper()}", engine=f"reference {r['implementation']}",
                         size=r["size"], threads=r["threads"], cell_updates_per_s=r["site_updates_per_s"],
                         best_per_s=r["best_per_s"], bytes_per_cell=r["bytes_per_site"], kernel=r["model"],
                         working_set_MiB=r.get("lattice_MiB")))
    ref1 = next(r["cell_updates_per_s"] for r in rows if r["engine"].startswith("reference bit") and r["threads"] == 1)
    for r in rows:
        rate = r.get("cell_updates_per_s")
        r["reference_1_thread_over_this"] = ref1 / rate if rate else None
        if r.get("bytes_per_cell") and rate:
            ceiling = bw[r["threads"]][0]
            r["ceiling_GB_per_s"] = ceiling / 1e9
            r["fraction_of_ceiling"] = r["bytes_per_cell"] * rate / ceiling
            if r.get("best_per_s"):  # best against best, as the ceiling is a best of 9
                r["best_fraction_of_ceiling"] = r["bytes_per_cell"] * r["best_per_s"] / ceiling
            r["ceiling_cell_updates_per_s"] = ceiling / r["bytes_per_cell"]
            r.update(machine.bound(rate, r["bytes_per_cell"], r["working_set_MiB"] * 2 ** 20, r["threads"],
                                   r["kernel"]))
            if r.get("best_per_s"):
                r["best_fraction_of_bound"] = r["best_per_s"] / r["bound_per_s"]
            if r.get("sweeps_per_pass"):  # against what one sweep a generation could do from memory
                side = int(r["size"].split("^")[0])  # both buffers of a plain sweep: a bit a cell each
                single = machine.bound(rate, r["bytes_per_cell"], side * side / 4, r["threads"], r["kernel"])
                r["fraction_of_single_sweep_bound"] = single["fraction_of_bound"]
    notes = [f"copy bandwidth (read + write), {t} thread(s): {bw[t][0] / 1e9:.2f} GB/s (best of 9, "
             f"partival.validate.benchmarks.lattice_gas.bandwidth)" for t in threads]
    notes.append("bit-packed states asserted equal to the look-up table (512^2 soup, 64 generations, "
                 "1 and 2 threads); the peers are checked cell for cell in cases/automata/")
    notes.append("fraction_of_ceiling: the median rate over the best 1 GiB copy (a DRAM ceiling: NOT a bound for "
                 "a lattice in the caches, kept for comparison); best_fraction_of_ceiling: the best rate over it. "
                 "fraction_of_bound: the median rate over the roofline of its own size (bound names it: the copy "
                 "bandwidth of the level its working set fits in, or the instruction bound), <= 1 when both are "
                 "bounds")
    notes += machine.notes()
    notes.append("lifelib: its plane, 1 thread (it has no threads); bgolly: QuickLife on the torus, "
                 "1 thread, rate from the difference of two runs")
    notes.append("lattice-gas rows: partival.validate.benchmarks.lattice_gas.measure at 1024^2 (site updates); "
                 "bytes_per_cell there = its bits per site in and out")
    notes.append(f"machine: {os.cpu_count()} logical CPUs, load average {os.getloadavg()[0]:.2f} at the "
                 "end (other processes share the cores: the 2-thread rows and the ceiling are then unreliable)")
    if quick:
        notes.append("quick mode: 1024^2, fewer generations")
    cols = ["model", "engine", "size", "threads", "cell_updates_per_s", "best_per_s",
            "reference_1_thread_over_this", "bytes_per_cell", "ceiling_GB_per_s",
            "ceiling_cell_updates_per_s", "fraction_of_ceiling", "status", "best_fraction_of_ceiling",
            "working_set_MiB"] + BOUND_COLUMNS + ["blocking", "sweeps_per_pass", "fraction_of_single_sweep_bound"]
    return {"columns": cols, "rows": [{c: r.get(c) for c in cols} for r in rows], "notes": notes}
