"""LBM throughput: million lattice updates per second (MLUPS) of a periodic D2Q9 BGK, the
reference (numpy specification, the fused numba kernels: the in-place AA pattern, the two-array
pull, the general kernel) beside lbmpy (plain C, OpenMP, AVX-512, both), on one and two threads,
against the memory-bandwidth roofline measured in the same run (a STREAM triad a = b + s c in
numba, 24 B per element; roofline MLUPS = BW / 144 B, since a double-precision D2Q9 update reads
and writes 9 x 8 bytes at least), and the in-place roofline (an update a = a + s b + c, 32 B an
element, none of its stores allocating a line: the bound of the AA pattern, which moves its 144 B
and no more, where the triad's and the two-array kernels' stores read their lines first).
Timings: repeats of a fixed number of steps after a warm-up, wall (time.perf_counter) and CPU
(time.process_time) seconds, the reference and lbmpy each in a kept child process of its own session
(`in_child`: the same share of a loaded machine); they are measured in alternation, two rounds of
(reference, lbmpy) per size and thread count, and the medians span both rounds, so that a burst
of load on the shared machine hits both alike.
"""
from __future__ import annotations

import os
import time

import numpy as np

from . import benchmark

BYTES_PER_CELL = 144


BEST = {}  # "last": the fastest repeat of the latest _median_time call; "cpu": its CPU seconds


def _times(fn, repeats):
    """[(wall, cpu) seconds] of `repeats` calls after one warm-up."""
    fn()  # warm-up
    out = []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        out.append((time.perf_counter() - t0, time.process_time() - c0))
    return out


def _median_time(fn, repeats):
    """Median wall time of `repeats` calls after one warm-up; the fastest is kept in BEST["last"],
    the median CPU seconds in BEST["cpu"]."""
    t = _times(fn, repeats)
    walls = [w for w, _ in t]
    BEST["last"], BEST["cpu"] = float(np.min(walls)), float(np.median([c for _, c in t]))
    return float(np.median(walls))


_BW = {}  # the bandwidth kernels, compiled once a process (each call compiled them again: ~0.25 s)


def _bandwidth_kernels() -> dict:
    if not _BW:
        import numba as nb

        import partival.reference.lbm.kernels  # noqa: F401  (sets the threading layer first)

        @nb.njit(parallel=True, cache=True)
        def triad(a, b, c, s):
            for i in nb.prange(a.size):
                a[i] = b[i] + s * c[i]

        @nb.njit(parallel=True, cache=True)
        def update(a, b, c, s):
            for i in nb.prange(a.size):
                a[i] = a[i] + s * b[i] + c[i]
        _BW.update(triad=triad, update=update)
    return _BW


def triad_bandwidth(threads: int, n: int, repeats: int = 5) -> float:
    """STREAM-triad bandwidth (B/s) on `threads` numba threads, arrays of n doubles."""
    import numba as nb
    triad = _bandwidth_kernels()["triad"]
    a, b, c = np.zeros(n), np.ones(n), np.full(n, 2.0)
    nb.set_num_threads(threads)
    t = _median_time(lambda: triad(a, b, c, 3.0), repeats)
    return 24.0 * n / t


def inplace_bandwidth(threads: int, n: int, repeats: int = 5) -> float:
    """Bandwidth (B/s) of an in-place update a = a + s b + c on `threads` numba threads, arrays of n
    doubles, 32 B per element: every line it stores it has loaded, so no store allocates a line (a
    triad's store to a does: 24 B counted, 32 B moved). The bound of a pattern that writes only
    what it read, as the AA pattern does."""
    import numba as nb
    update = _bandwidth_kernels()["update"]
    a, b, c = np.zeros(n), np.ones(n), np.zeros(n)
    nb.set_num_threads(threads)
    t = _median_time(lambda: update(a, b, c, 1e-3), repeats)
    return 32.0 * n / t


def in_child(name: str, fn, *args):
    """fn(*args) in the kept child `name`: a session of its own, as lbmpy's child has. The kernel
    schedules by session (autogroup: each session an equal share of the CPU), so a reference timed
    in the benchmark's own process shared one share with everything else of its session, while
    each lbmpy child had one to itself: at load average 16, 10 % of a core against 25 % (measured
    from the CPU and wall seconds), which made the wall-clock ratios lbmpy's."""
    from partival.validate.adapters.child import run_isolated
    return run_isolated(fn, *args, timeout=900, keep=name)


def numba_layer() -> str:
    """'numba <version>, threading layer <layer>' of the process that ran the kernels (call there)."""
    import numba
    return f"numba {numba.__version__}, threading layer {numba.threading_layer()}"


def steps_for(cells: int) -> int:
    return max(5, int(1e7 / cells))  # about 0.1-0.2 s a call at 50-100 MLUPS


def reference_times(size: int, threads: int, variant: str, repeats: int) -> tuple[int, list]:
    """(cells x steps, [(wall, cpu)]) of the reference: 'numpy' (the specification),
    'numba-general' (the engine's fused collide-stream kernel with walls and force support),
    'numba-periodic' (the periodic BGK kernel); the kernels on their padded storage."""
    import numba as nb

    from partival.reference.lbm import kernels as k
    rng = np.random.default_rng(0)
    f0 = k.WT[:, None, None] * (1 + 0.01 * rng.standard_normal((9, size, size)))
    f, g = k.pair(size, size)  # the kernels' padded storage (reference/lbm/kernels.py)
    f[:, :size, :size] = f0
    nb.set_num_threads(threads)
    n = steps_for(size * size)
    if variant == "numpy":
        from partival.reference import lbm

        class Lat:  # the specification's inputs for a periodic BGK without force, inlet or body
            st = lbm.D2Q9
            omega_plus = omega_minus = 1 / 0.6
            force = np.zeros(2)
            walls = False
            openings = body = None
        n = max(2, n // 20)
        return size * size * n, _times(lambda: lbm.step_numpy(f0, Lat, n), repeats)
    if variant == "numba-AA":  # in place, one set of 9 arrays; an even number of steps (ordinary layout)
        from partival.reference.lbm import kernels_aa as aa
        p = aa.aa_planes("D2Q9", (size, size))
        aa.aa_load(p, f0)
        n += n % 2
        return size * size * n, _times(lambda: aa.run_aa9(p, size, size, n, 0, 1 / 0.6), repeats)
    if variant == "numba-periodic, unpadded":  # plain (9, n, n) arrays: the 4 KiB aliasing shown
        f, g = f0.copy(), np.empty_like(f0)
        return size * size * n, _times(lambda: k.run_periodic_bgk(f, g, size, size, n, 1 / 0.6), repeats)
    if variant == "numba-general":  # about 5 x slower than the periodic kernel: fewer steps
        n = max(5, n // 4)
        return size * size * n, _times(lambda: k.run_parallel(f, g, size, size, n, 1 / 0.6, 1 / 0.6, 0.0, 0.0,
                                                                False, False, 0.0, 0.0), repeats)
    return size * size * n, _times(lambda: k.run_periodic_bgk(f, g, size, size, n, 1 / 0.6), repeats)


def reference_mlups(size: int, threads: int, variant: str, repeats: int) -> tuple[float, float]:
    """(median, best) MLUPS of reference_times."""
    work, t = reference_times(size, threads, variant, repeats)
    walls = [w for w, _ in t]
    return work / np.median(walls) / 1e6, work / np.min(walls) / 1e6


_STEPS: dict = {}  # (size, variant) -> lbmpy LatticeBoltzmannStep, kept by the benchmark's child


def lbmpy_times_child(size, variants, repeats) -> list:
    """[(variant, threads, cells x steps, [(wall, cpu)])] of lbmpy at one size, in a child. The
    benchmark's child is kept between its rounds, and each (size, variant) is generated and
    compiled once there (code generation is not what is timed, and took about 5 s a kernel)."""
    from lbmpy import LBMConfig, LBStencil, Method, Stencil
    from lbmpy.lbstep import LatticeBoltzmannStep

    from partival.validate.adapters.lbmpy_engine import kernel_config
    out = []
    for name, threads, avx in variants:
        if (size, name) not in _STEPS:
            _STEPS[size, name] = LatticeBoltzmannStep(
                domain_size=(size, size), periodicity=(True, True),
                lbm_config=LBMConfig(stencil=LBStencil(Stencil.D2Q9), method=Method.SRT,
                                     relaxation_rate=1 / 0.6, compressible=True),
                config=kernel_config(threads, avx), name=f"b{size}")
        step = _STEPS[size, name]
        n = steps_for(size * size)
        out.append((name, threads, size * size * n, _times(lambda: step.run(n), repeats)))
    return out


def lbmpy_mlups_child(sizes, variants, repeats) -> list:
    """[(size, variant, threads, median MLUPS, best MLUPS)] measured inside a child process."""
    out = []
    for size in sizes:
        for name, threads, work, t in lbmpy_times_child(size, variants, repeats):
            walls = [w for w, _ in t]
            out.append((size, name, threads, work / np.median(walls) / 1e6, work / np.min(walls) / 1e6))
    return out


def has_avx512() -> bool:
    try:
        return "avx512f" in open("/proc/cpuinfo").read()
    except OSError:
        return False


def _row(size, engine, variant, threads, work, times):
    walls, cpus = [w for w, _ in times], [c for _, c in times]
    return dict(size=size, engine=engine, variant=variant, threads=threads,
                mlups=work / np.median(walls) / 1e6, best_mlups=work / np.min(walls) / 1e6,
                cpu_mlups=work * threads / np.median(cpus) / 1e6)


def roofline_rows(sizes, thread_counts, bytes_per_cell: int, n: int, repeats: int, what: str) -> tuple[list, dict]:
    """The roofline rows (one per size and thread count) and {threads: MLUPS}: a triad of n doubles
    measured on each thread count over bytes_per_cell a cell update (`what` names the bytes); and
    beside it the in-place roofline (inplace_bandwidth over the same bytes), {("in place", threads):
    MLUPS} in the same dict: the bound of a pattern without write-allocate (numba-AA)."""
    rows, roof = [], {}
    for t in thread_counts:
        for key, name, fn, per in ((t, "triad", triad_bandwidth, 24), (("in place", t), "in-place update",
                                                                       inplace_bandwidth, 32)):
            bw = fn(t, n, repeats)
            cpu = per * n * t / BEST["cpu"] / bytes_per_cell / 1e6  # cpu_mlups: per CPU second, x threads
            roof[key], roof["cpu", key] = bw / bytes_per_cell / 1e6, cpu
            for size in sizes:
                rows.append(dict(size=size, engine="roofline" if key == t else "roofline (in place)",
                                 variant=f"{name} {bw / 1e9:.1f} GB/s / {what}", threads=t, mlups=roof[key],
                                 best_mlups=None, cpu_mlups=cpu))
    return rows, roof


def pooled_roofline(rounds: list, bytes_per_cell: int, what: str) -> list:
    """The two roofline rows of one size and thread count from the roofline_rows of each round:
    median MLUPS and CPU MLUPS over the rounds (measured beside the kernels, round by round, so
    that a fraction compares two measurements under the same load)."""
    out = []
    for kind, name in (("roofline", "triad"), ("roofline (in place)", "in-place update")):
        rs = [r for rows in rounds for r in rows if r["engine"] == kind]
        m, c = float(np.median([r["mlups"] for r in rs])), float(np.median([r["cpu_mlups"] for r in rs]))
        out.append(dict(rs[0], mlups=m, cpu_mlups=c, variant=f"{name} {m * bytes_per_cell / 1e3:.1f} GB/s / {what}"))
    return out


def add_ratios(rows, roofline_vs_lbmpy: bool = True):
    """Each row's fractions of the two rooflines of its size and thread count (the roofline rows
    among `rows`), wall and CPU, and its wall and CPU
    ratios to the best lbmpy variant there (roofline_vs_lbmpy: the roofline rows get them too)."""
    for r in rows:
        here = [q for q in rows if q["size"] == r["size"] and q["threads"] == r["threads"]]
        for kind, col in (("roofline", "of_roofline"), ("roofline (in place)", "of_inplace_roofline")):
            bound = [q for q in here if q["engine"] == kind]
            r[col] = r["mlups"] / bound[0]["mlups"] if bound else None
            r[col + "_cpu"] = (r["cpu_mlups"] / bound[0]["cpu_mlups"]
                               if bound and r["cpu_mlups"] and bound[0]["cpu_mlups"] else None)
        peers = [q for q in rows if q["engine"] == "lbmpy" and q["size"] == r["size"] and q["threads"] == r["threads"]]
        if r["engine"].startswith("roofline") and not roofline_vs_lbmpy:
            peers = []
        r["vs_best_lbmpy"] = r["mlups"] / max(q["mlups"] for q in peers) if peers else None
        cpu = [q["cpu_mlups"] for q in peers]
        r["vs_best_lbmpy_cpu"] = r["cpu_mlups"] / max(cpu) if cpu and r["cpu_mlups"] else None


def _lbmpy_variants(t):
    out = [("plain C", 1, False)] if t == 1 else [("OpenMP", t, False)]
    if has_avx512():
        out.append(("AVX-512", 1, True) if t == 1 else ("AVX-512 + OpenMP", t, True))
    return out


@benchmark("lbm_mlups", "LBM D2Q9 BGK, periodic: MLUPS of the reference and lbmpy beside the roofline", alone=True)
def mlups(quick: bool) -> dict:
    cores = min(2, os.cpu_count() or 1)
    if quick:  # the short mode: one thread
        return measure([128], [1], 1, rounds=1, quick=True)
    return measure([256, 1024], sorted({1, cores}), 2, rounds=2)  # 4 timed calls a variant, as lbm3d_mlups


VARIANTS = ("numba-AA", "numba-periodic", "numba-periodic, unpadded", "numba-general", "numpy")


def rounds_table(sizes, thread_counts, rounds, repeats, notes, lbmpy, child, variants, ref_times, peer_times,
                 bytes_per_cell, what, roof):
    """The rows of an LBM throughput table (this one and lbm3d's): per size and thread count,
    `rounds` alternating rounds of (the rooflines, each reference variant in the kept child
    CHILD_ref, lbmpy in the kept child CHILD), pooled. variants(size, threads): the reference's
    variants there; ref_times, peer_times: the timing functions run in the children; roof: (n,
    repeats) of the bandwidth measurements; lbmpy: whether to time it (an EngineError makes it n/a
    for the rest, in notes). Both children are discarded at the end but for CHILD_ref (numba_layer
    asks it)."""
    from partival.validate.adapters.child import EngineError, discard, run_isolated
    rows = []
    for size in sizes:
        for t in thread_counts:
            ref, peer, roofs = {}, {}, []
            for _ in range(rounds):  # alternating rounds of (rooflines, reference, lbmpy), pooled
                roofs.append(in_child(f"{child}_ref", roofline_rows, [size], [t], bytes_per_cell, *roof, what)[0])
                for v in variants(size, t):
                    work, times = in_child(f"{child}_ref", ref_times, size, t, v, repeats)
                    ref.setdefault(v, [work, []])[1].extend(times)
                if lbmpy:
                    try:
                        for name, th, work, times in run_isolated(peer_times, size, _lbmpy_variants(t),
                                                                  repeats, timeout=900, keep=child):
                            peer.setdefault((name, th), [work, []])[1].extend(times)
                    except EngineError as e:
                        notes.append(f"lbmpy: n/a ({e})")
                        lbmpy = False
            rows += pooled_roofline(roofs, bytes_per_cell, what)
            rows += [_row(size, "reference", v, t, w, ts) for v, (w, ts) in ref.items()]
            rows += [_row(size, "lbmpy", name, th, w, ts) for (name, th), (w, ts) in peer.items()]
    discard(child)  # its kernels and fields: not kept beyond the benchmark
    return rows


def measure(sizes, thread_counts, repeats: int, rounds: int = 2, variants=VARIANTS, quick: bool = False) -> dict:
    """The benchmark's table at the given sizes and thread counts, `rounds` alternating rounds of
    (reference, lbmpy) pooled; numpy (if among `variants`) at the smallest size on one thread only."""
    import importlib.util

    from partival.validate.adapters.child import discard
    cores = min(2, os.cpu_count() or 1)
    notes = []
    lbmpy = importlib.util.find_spec("lbmpy") is not None
    if not lbmpy:
        notes.append("lbmpy: n/a (lbmpy is not installed)")
    rows = rounds_table(sizes, thread_counts, rounds, repeats, notes, lbmpy, "lbm_mlups",
                        lambda size, t: [v for v in variants if v != "numpy" or (t == 1 and size == min(sizes))],
                        reference_times, lbmpy_times_child, BYTES_PER_CELL, "144 B",
                        (2 ** 21, 2) if quick else (2 ** 24, 5))
    add_ratios(rows)
    layer = in_child("lbm_mlups_ref", numba_layer)
    discard("lbm_mlups_ref")
    from partival.reference.lbm.kernels import layout
    notes.append(f"{layer}; load average "
                 f"{os.getloadavg()[0]:.1f} at the end (2 shared cores).")
    notes.append("MLUPS = cells x steps / median wall time; roofline = triad bandwidth / 144 B per cell "
                 "(9 doubles read + 9 written), measured on the same threads in each round beside the kernels (the "
                 "median over the rounds); roofline (in place) = "
                 "the bandwidth of an in-place update a = a + s b + c (32 B an element, no store allocates a "
                 "line: a triad's does, so its 24 B counted are 32 B moved) / 144 B, the bound of the AA "
                 "pattern, which moves exactly its 144 B (of_inplace_roofline); the two-array kernels' "
                 "stores allocate their lines, ~216 B real a cell against the 144 B counted.")
    notes.append("numba-AA: periodic BGK in the AA pattern (Bailey et al. 2009), in place on one set of 9 arrays "
                 "(partival.reference.lbm.kernels_aa.run_aa9; tested against the numpy specification to round-off), "
                 "an even number of steps a call.")
    notes.append("numba-periodic: the fused pull-form BGK kernel (tested against the numpy "
                 "specification to round-off) on its padded storage; 'unpadded': the same kernel on plain "
                 "(9, n, n) arrays; numba-general: the engine's collide-stream kernel (walls, force, TRT); "
                 "numpy: the readable specification (np.roll; at the smaller size only, one thread).")
    notes.append("storage of the numba kernels: planes padded to " + ", ".join(
        f"{n}^2 -> {layout(n, n)[0]} x {layout(n, n)[1]}" for n in sizes) + " (partival.reference.lbm.kernels.layout: "
                 "each of a step's 18 memory streams in its own L1 set; docs/lbm.md)")
    if quick:
        notes.append("short mode: 128^2 on one thread; the full report runs 256^2 and 1024^2 on 1 and "
                     f"{cores} threads")
    notes.append(f"mlups: median over {rounds} alternating round(s) of {repeats} repeats; best_mlups: the fastest "
                 "repeat; cpu_mlups: cells x steps x threads / median CPU seconds (what the kernel does per core it is "
                 "given on a shared machine); of_roofline and vs_best_lbmpy use the wall medians, "
                 "vs_best_lbmpy_cpu and of_(inplace_)roofline_cpu the CPU ones (the bandwidths, too, per CPU "
                 "second: on a loaded machine a wall-clock fraction compares shares of the CPU, not the memory).")
    return dict(columns=["size", "engine", "variant", "threads", "mlups", "best_mlups", "cpu_mlups", "of_roofline",
                         "of_inplace_roofline", "of_roofline_cpu", "of_inplace_roofline_cpu", "vs_best_lbmpy",
                         "vs_best_lbmpy_cpu"],
                rows=rows, notes=notes)
