"""Lattice-gas throughput: site updates per second of the readable look-up-table engine (numpy)
and of the bit-sliced engine (numba), FHP-I and HPP, at 1024^2 and 4096^2 sites (and the
bit-sliced engine at 16384^2, beyond the caches), 1 and 2 threads, beside the machine's memory
bandwidth measured in the same run (chapter 10.3.3: a lattice gas is memory cycling through a
look-up table, so memory bandwidth is its ceiling).

Bandwidth: a STREAM-style copy (McCalpin 1995) of a 1 GiB uint64 array with the same numba
threads, bytes = read + write, best of repeats (as STREAM). A bit-sliced site update moves nbits bits in
and nbits out: 1.5 bytes for FHP-I, 1 byte for HPP; fraction of the ceiling = bytes per site x
site updates per second / copy bandwidth: the SINGLE-SWEEP ceiling (a kernel that streams the
lattice from memory once a step). Every timed bit-sliced configuration at 1024^2 and 4096^2 is
first run from the same state as the look-up-table engine and asserted to give identical states.

At 16384^2 a second row a thread count runs temporal blocking (BitEngine.BLOCKING: tiles of rows,
several sweeps a pass, asserted equal to the plain sweeps): memory traffic bytes_per_site /
sweeps_per_pass a site update, so its fraction of the single-sweep ceiling can pass 1.
The bound that applies at each size (fraction_of_bound, bound names it): the copy bandwidth of the
cache level the working set fits in, measured by a copy of that size, or the kernel's
instruction bound, whichever is tighter (partival.validate.benchmarks.roofline).
"""
from __future__ import annotations

import time

import numpy as np

from partival.reference import lattice_gas as lg
from partival.reference import scene as scene_mod
from . import benchmark

MODELS = {"fhp1": ("triangular", 1.5), "hpp": ("square", 1.0)}
LARGE = 16384  # FHP-I: 387 MiB in both buffers, beyond the caches (bit-sliced only)
REPEAT = 2e9  # site updates a timed repeat: 0.1-0.3 s at the bit-sliced rates (0.8e10-2.6e10 /s)


def _scene(model, n):
    lattice = MODELS[model][0]
    raw = {"case": {"method": "lattice_gas", "title": "bench"},
           "geometry": {"lattice": lattice, "nx": n, "ny": n},
           "initial": {"d": 0.3, "flow": "shear_wave", "amplitude": 0.1, "seed": 1},
           "time": {"steps": 1, "implementation": "bitsliced"},
           "effects": {"collision": {"model": model, "chirality": "random"}}}
    return scene_mod.from_dict(raw, f"<bench {model} {n}>")


def bandwidth(threads, mib=1024, repeats=9) -> float:
    """Copy bandwidth in bytes/s (read + write) with `threads` numba threads: (best wall, median
    CPU time / threads) of `repeats` copies of a `mib` MiB array. The best, as STREAM reports it:
    on this shared machine the 2-thread median of a 1 GiB copy ranged 32-48 GB/s between runs, and
    the ceiling is what the memory can do, not what a neighbour left (1 GiB: far beyond the
    caches; a 256 MiB copy with 2 threads read 19-27 GB/s where 1 GiB read 37-46)."""
    from partival.reference.lattice_gas import bits as B

    K = B.kernels()
    K["nb"].set_num_threads(threads)
    a = np.ones(mib * 2 ** 20 // 8, np.uint64)
    b = np.empty_like(a)
    K["copy"](a, b)
    times, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        K["copy"](a, b)
        times.append(time.perf_counter() - t0)
        cpu.append((time.process_time() - c0) / threads)
    return 2 * a.nbytes / float(np.min(times)), 2 * a.nbytes / float(np.median(cpu))


def _rate(engine, steps, repeats, threads=1, counts=None):
    """(median wall s, min wall s, median CPU s / threads, median busy cores) of `steps` steps
    after a warm-up. The CPU-time figure is what the wall time would be on otherwise idle cores
    if every thread was busy; busy cores (CPU time / wall time) says whether they were."""
    engine.advance(0, 2, counts)  # warm-up
    times, cpu, busy = [], [], []
    for r in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        engine.advance(2 + r * steps, steps, counts)
        wall, used = time.perf_counter() - t0, time.process_time() - c0
        times.append(wall)
        cpu.append(used / threads)
        busy.append(used / wall)
    return float(np.median(times)), float(np.min(times)), float(np.median(cpu)), float(np.median(busy))


def _bit_row(model, n, th, eng, steps, repeats, machine=None, **extra):
    """A bit-sliced row: `steps` steps of eng timed `repeats` times (see _rate); machine: a
    roofline.Machine that samples the row's copy bound just before the timing (and again when
    the bound is taken, after it)."""
    lattice_MiB = (eng.a.nbytes + eng.b.nbytes) / 2 ** 20
    if machine is not None:
        machine.sample(working_set(dict(extra, lattice_MiB=lattice_MiB)), th)
    med, best, cpu, busy = _rate(eng, steps, repeats, th)
    work = n * n * steps
    extra.setdefault("implementation", "bit-sliced (numba)")
    return dict(model=model, size=f"{n}^2", threads=th,
                site_updates_per_s=work / med, best_per_s=work / best, cpu_per_s=work / cpu,
                busy_cores=busy, lattice_MiB=lattice_MiB,
                bytes_per_site=MODELS[model][1], fraction_of_ceiling=None, **extra)


def soup(system, rng):
    """A random state, each link occupied with probability 1/4 (as measure_large's planes), (ny,
    nx) uint8. The kernels are branch-free, so a rate does not depend on the state; the cases'
    shear-wave start (initial_cells) took ~3 s at 4096^2, most of this benchmark's set-up."""
    shape, bits = system.shape, np.uint8((1 << system.lat.nbits) - 1)
    c = rng.integers(0, 256, shape, dtype=np.uint8) & rng.integers(0, 256, shape, dtype=np.uint8)
    return np.where(system.solid, 0, c & bits).astype(np.uint8)


def measure(model, n, threads, quick, machine=None):
    """Rows for one model and size: LUT (1 thread) and bit-sliced at each thread count (machine:
    see _bit_row)."""
    sc = _scene(model, n)
    sys_ = lg.System(sc)
    cells = soup(sys_, np.random.default_rng(0))
    sites = n * n
    rows = []
    lut = lg.LutEngine(sys_, cells.copy(), seed=7)
    lut_steps = 1 if n >= 4096 or quick else 3
    med, best, cpu, busy = _rate(lut, lut_steps, 1 if quick else 3)
    rows.append(dict(model=model, size=f"{n}^2", implementation="lut (numpy)", threads=1,
                     site_updates_per_s=sites * lut_steps / med, best_per_s=sites * lut_steps / best,
                     cpu_per_s=sites * lut_steps / cpu, busy_cores=busy,
                     bytes_per_site=None, fraction_of_ceiling=None, identical="reference"))
    ref = lg.LutEngine(sys_, cells.copy(), seed=7)
    ref.advance(0, 3)
    for th in threads:
        eng = lg.BitEngine(sys_, cells.copy(), 7, th)  # checked, then timed on from there
        eng.advance(0, 3)
        same = bool(np.array_equal(eng.state(), ref.state()))
        assert same, f"bit-sliced ({th} threads) differs from the look-up table at {model} {n}^2"
        steps = max(4, int((2e8 if quick else REPEAT) / sites))
        # the same with per-row link counts accumulated every step (what the cases run)
        counts = np.zeros((2, sys_.lat.nbits, n), np.int64)
        cmed = _rate(eng, steps, 3, th, counts)[0]
        rows.append(_bit_row(model, n, th, eng, steps, 3 if quick else 5, machine,
                             with_counts_per_s=sites * steps / cmed, identical=same))
    return rows


def measure_large(model, n, threads, blocking=None, machine=None):
    """Bit-sliced rows at a size beyond the caches (the memory-bound case), from a random state
    (occupation 1/4 a link) built directly as planes: the look-up table and the uint8 initial
    state would need gigabytes there. The kernels are those asserted identical to the look-up
    table at the smaller sizes. blocking: (band, depth) of temporal blocking for a second row a
    thread count (its states asserted equal to the plain sweeps' after depth + 3 steps)."""
    sys_ = lg.System(_scene(model, n))
    rng = np.random.default_rng(0)
    shape = (sys_.lat.nbits, n, n // 64)
    planes = rng.integers(0, 2 ** 64, size=shape, dtype=np.uint64, endpoint=False)
    planes &= rng.integers(0, 2 ** 64, size=shape, dtype=np.uint64, endpoint=False)
    rows, steps = [], max(4, int(REPEAT / (n * n)))
    for th in threads:
        rows.append(_bit_row(model, n, th, lg.BitEngine(sys_, None, 7, th, planes=planes, blocking=None),
                             steps, 5, machine, with_counts_per_s=None,
                             identical="kernels checked at the smaller sizes"))
        if not blocking:
            continue
        band, depth = blocking
        plain = lg.BitEngine(sys_, None, 7, th, planes=planes, blocking=None)
        blocked = lg.BitEngine(sys_, None, 7, th, planes=planes, blocking=blocking)
        plain.advance(0, depth + 3)
        blocked.advance(0, depth + 3)
        same = bool(np.array_equal(plain.a, blocked.a))
        assert same, f"temporal blocking ({th} threads) differs from the plain sweeps at {model} {n}^2"
        del plain
        tile_bytes = 2 * th * blocked.a.shape[0] * blocked.nblk * (band + 2 * depth + 2) * blocked.a.shape[2] * 8
        # n steps are n + 1 sweeps (collide first, stream last): whole passes of depth sweeps
        whole = -(-(steps + 1) // depth) * depth - 1
        rows.append(_bit_row(model, n, th, blocked, whole, 5, machine, with_counts_per_s=None,
                             identical=same, blocking=f"{band} block-rows x {depth} sweeps a pass",
                             sweeps_per_pass=depth, tile_MiB=tile_bytes / 2 ** 20,
                             halo_overhead=(depth - 1) / band,
                             implementation="bit-sliced temporal blocking (numba)"))
    return rows


BOUND_COLUMNS = ["bound", "bound_per_s", "fraction_of_bound", "best_fraction_of_bound", "level",
                 "copy_GB_per_s", "copy_median_GB_per_s", "memory_bound_per_s", "instruction_bound_per_s",
                 "instruction_cores"]


def working_set(r) -> float:
    """Bytes a bit-sliced row's sweeps stream: both buffers, or a temporal-blocking row's tiles."""
    return (r.get("tile_MiB") or r["lattice_MiB"]) * 2 ** 20


def add_bound(r, machine, kernel, rate_key="site_updates_per_s", best_key="best_per_s"):
    """The roofline of a bit-sliced row (partival.validate.benchmarks.roofline): the tighter of the
    copy bandwidth of the cache level its working set fits in (both buffers; a temporal-blocking
    row: its tiles, which every sweep streams) and the instruction bound of its kernel."""
    r.update(machine.bound(r[rate_key], r["bytes_per_site"], working_set(r), r["threads"], kernel))
    if r.get(best_key):
        r["best_fraction_of_bound"] = r[best_key] / r["bound_per_s"]


def compile_kernels(threads=(1, 2), blocked: bool = True) -> None:
    """Compile what the benchmark runs (numba, to its disk cache), on small lattices: the look-up
    table, the bit-sliced sweeps on each of `threads` with and without counts, temporal blocking
    (blocked), the copy and the roofline's kernels. Measures nothing."""
    from partival.reference.lattice_gas import bits as B
    from . import roofline

    nb = B.kernels()["nb"]
    threads = [t for t in threads if t <= nb.config.NUMBA_NUM_THREADS]
    for model in MODELS:
        sc = _scene(model, 256)
        sys_ = lg.System(sc)
        cells = lg.initial_cells(sc, sys_, np.random.default_rng(0))
        lg.LutEngine(sys_, cells.copy(), seed=7).advance(0, 1)
        for th in threads:
            for blocking in (None, (8, 4)) if blocked else (None,):
                eng = lg.BitEngine(sys_, cells.copy(), 7, th, blocking=blocking)
                eng.advance(0, 2)
                eng.advance(2, 2, np.zeros((2, sys_.lat.nbits, 256), np.int64))
    bandwidth(threads[-1], mib=1, repeats=1)
    roofline.copy_bandwidth(2 ** 16, threads[-1], repeats=1, moved=2 ** 16)
    roofline.clock_hz(links=1000, repeats=1)


@benchmark("lattice_gas", "Lattice gas: site updates per second and the memory ceiling", alone=True,
           warm=compile_kernels)
def lattice_gas_benchmark(quick: bool) -> dict:
    from partival.reference.lattice_gas import bits as B
    from .roofline import Machine

    nb = B.kernels()["nb"]
    machine = Machine(quick)
    threads = [t for t in (1, 2) if t <= nb.config.NUMBA_NUM_THREADS]
    sizes = [1024] if quick else [1024, 4096]
    bw = {t: bandwidth(t, 64 if quick else 1024) for t in threads}
    rows = []
    for model in MODELS:
        for n in sizes:
            rows += measure(model, n, threads, quick, machine)
        if not quick:
            rows += measure_large(model, LARGE, threads, lg.BitEngine.BLOCKING, machine)
    for r in rows:
        if r["bytes_per_site"]:
            r["memory_GB_per_s"] = r["bytes_per_site"] * r["site_updates_per_s"] / 1e9
            r["ceiling_GB_per_s"] = bw[r["threads"]][0] / 1e9
            r["fraction_of_ceiling"] = r["bytes_per_site"] * r["site_updates_per_s"] / bw[r["threads"]][0]
            r["best_fraction"] = r["bytes_per_site"] * r["best_per_s"] / bw[r["threads"]][0]
            r["cpu_ceiling_GB_per_s"] = bw[r["threads"]][1] / 1e9
            r["cpu_fraction"] = r["bytes_per_site"] * r["cpu_per_s"] / bw[r["threads"]][1]
            add_bound(r, machine, r["model"])
    lut = {(r["model"], r["size"]): r["site_updates_per_s"] for r in rows if r["threads"] == 1
           and r["implementation"].startswith("lut")}
    for r in rows:
        ref = lut.get((r["model"], r["size"]))
        r["speedup_vs_lut"] = r["site_updates_per_s"] / ref if ref else None
    import os

    notes = [f"copy bandwidth (read + write), {t} thread(s): {bw[t][0] / 1e9:.2f} GB/s wall-clock (best of 9), "
             f"{bw[t][1] / 1e9:.2f} GB/s per CPU time / threads (median)" for t in threads]
    notes.append("cpu_* columns: rates from the process CPU time divided by the threads, i.e. the wall "
                 "time the run would take on otherwise idle cores if every thread was busy; busy_cores "
                 "(CPU time / wall time) says whether they were: about 1 per thread, or the threads "
                 "waited and the cpu_* columns overstate the rate")
    notes.append("lattice_MiB: both stored buffers; a lattice that fits the caches (this machine: "
                 "L2 per core and a shared L3, `lscpu`) can run above the copy bandwidth of a 256 MiB "
                 "array, i.e. a fraction above 1")
    notes.append(f"{LARGE}^2: beyond the caches, the memory-bound case; bit-sliced only (a random "
                 "state built as planes; the look-up table would need gigabytes there)")
    notes.append("with_counts_per_s: the bit-sliced engine with the per-row link counts accumulated "
                 "every step, as the cases run it (the other rates: the automaton alone)")
    notes.append(f"machine: {os.cpu_count()} logical CPUs, load average {os.getloadavg()[0]:.2f} at the "
                 "end of the run (other processes share the cores: a load above the core count makes "
                 "the 2-thread rows and the bandwidth unreliable)")
    notes.append(f"medians of 5 timed repeats of about {REPEAT:.0e} site updates (3 for the look-up table and "
                 "the with-counts rates) after a warm-up; bit-sliced states asserted identical "
                 "to the look-up-table engine after 3 steps from the same state")
    notes.append("fraction_of_ceiling (and best_/cpu_fraction): bytes_per_site (one sweep's traffic: nbits "
                 "bits in and out a site) x rate over the 1 GiB copy, the SINGLE-SWEEP ceiling (the most a "
                 "kernel that streams the lattice once a step can do); a temporal-blocking row streams it "
                 "once every sweeps_per_pass steps (bytes_per_site / sweeps_per_pass a site update from "
                 "memory, plus halo_overhead of recomputed rows), so it can pass 1")
    notes += machine.notes()
    if quick:
        notes.append("quick mode: 1024^2 only, fewer steps")
    cols = ["model", "size", "implementation", "threads", "site_updates_per_s", "best_per_s",
            "cpu_per_s", "busy_cores", "with_counts_per_s", "speedup_vs_lut", "bytes_per_site", "memory_GB_per_s", "ceiling_GB_per_s",
            "fraction_of_ceiling", "best_fraction", "cpu_ceiling_GB_per_s", "cpu_fraction", "lattice_MiB",
            "identical"] + BOUND_COLUMNS + ["blocking", "sweeps_per_pass", "tile_MiB", "halo_overhead"]
    return {"columns": cols, "rows": [{c: r.get(c) for c in cols} for r in rows], "notes": notes}
