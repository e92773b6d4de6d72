"""Rooflines that are bounds at every size (the bit-packed automata and the lattice gases).

A kernel that streams a lattice of W bytes (both buffers) is bounded by two things, and the
tighter one is the roofline of that size:

  memory       the copy bandwidth of the level of the memory hierarchy the working set fits in
               (L1, L2, L3 or DRAM), measured by a copy of THE SAME working-set size on the same
               threads (half the bytes read, half written, each thread copying its own share
               `reps` times in one compiled call, so a cache-sized copy is not a call overhead),
               the fastest of the repeats as STREAM takes it (a bound is what the level can do;
               on a shared machine the median reads what the neighbours left of it: reported
               beside, copy_median_GB_per_s); rate <= bandwidth / bytes per site.
  instruction  the kernel's own vector-ALU operations per 64-bit word (counted from its
               algebra, OPS below), at the measured clock and SIMD width: rate <= clock x
               pipes x lanes / instructions per word x 64 sites a word, with lanes = SIMD bits /
               64 from the CPU flags (avx512f 512, avx2 256, else 128), pipes = VECTOR_PIPES
               and, where the CPU has AVX-512 (vpternlogq: any three-input boolean function in
               one instruction), instructions >= ops / 2 (two binary ops fuse at most); times
               the cores the threads run on (a row of n threads on n cores can issue n cores'
               worth: min(threads, the CPUs this process may use)).

Clock: timed dependent chains x += x >> 17 in numba (a shift and an add a link, each one
cycle of latency on any x86 core: 2 cycles a link), the fastest of many short ones (the
highest clock seen: the bound must not be below what the kernel can reach).
The fraction of the tighter bound is <= 1 whenever both bounds are true bounds; bound() picks
it and names it ("L2 copy", "L3 copy", "DRAM copy", "instruction").
"""
from __future__ import annotations

import time
from pathlib import Path

import numba as nb  # (the benchmark registry imports numba anyway)
import numpy as np

# Vector ALU instructions issued per cycle at most: 4 on AMD Zen 4 and 5 (four FP/vector pipes,
# bitwise ops on all four), 3 on Intel Golden Cove; the larger, so the bound holds on either.
VECTOR_PIPES = 4

# Vector-ALU operations per 64-bit word of each kernel's hot loop, counted from its source
# (xor, and, or, and-not, shift, add, multiply each 1; loads and stores not counted):
OPS = {
    # automata.kernels.band_life, the sweep down the rows that every benchmarked size (nx a
    # multiple of 512) runs: 5 for the row's sums, each row summed once, + 14 for the rule.
    # (Its minimum in three-input instructions, 4 + 6 = 10 a word, is above 19 / 2: the AVX-512
    # halving below stays a bound.) The groups of band_rows (other widths) do 21.5.
    "life": 5 + 14,
    # lattice_gas.kernels.flat_tri, FHP-I random chirality: 6 pulls x 8 (branch-free shifted
    # pull: 3 shifts, 2 masks, 2 ors + 1 shift) + collision 42 (axes 3, head-on pairs 9,
    # triple 9, flips 15, xors 6) + the counter hash 11 (mix 9 with 2 multiplies, index 2)
    "fhp1": 6 * 8 + 42 + 11,
    # lattice_gas.kernels.flat_sq: 4 pulls x 8 + the pair flip 7 + 4 xors
    "hpp": 4 * 8 + 7 + 4,
}

LEVELS = ("L1", "L2", "L3")


def cpu_flags() -> set:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


def simd_bits(flags=None) -> int:
    """Widest SIMD register of the CPU flags: 512 (avx512f), 256 (avx2) or 128."""
    flags = cpu_flags() if flags is None else flags
    return 512 if "avx512f" in flags else 256 if "avx2" in flags else 128


def caches() -> dict:
    """{level: (bytes, CPUs sharing one)} of the data/unified caches of cpu0 (sysfs)."""
    out = {}
    for d in sorted(Path("/sys/devices/system/cpu/cpu0/cache").glob("index*")):
        try:
            if (d / "type").read_text().strip() == "Instruction":
                continue
            level = f"L{(d / 'level').read_text().strip()}"
            size = (d / "size").read_text().strip()
            n = int(size[:-1]) * {"K": 2 ** 10, "M": 2 ** 20, "G": 2 ** 30}[size[-1]] if size[-1] in "KMG" else int(size)
            cpus = (d / "shared_cpu_list").read_text().strip()
            shared = sum(int(b) - int(a) + 1 for a, _, b in (p.partition("-") if "-" in p else (p, "", p)
                                                             for p in cpus.split(",")))
            out[level] = (n, shared)
        except (OSError, ValueError, KeyError):
            continue
    return out


def level_of(ws_bytes: float, threads: int, cache: dict) -> str:
    """The smallest level that holds a working set of ws_bytes on `threads` cores (a per-core
    cache counts once a thread; a shared one once), else DRAM."""
    for level in LEVELS:
        if level in cache:
            size, shared = cache[level]
            if ws_bytes <= size * (threads if shared == 1 else max(1, threads // shared)):
                return level
    return "DRAM"


@nb.njit(parallel=True, cache=True)
def copy_rep(a, b, parts, reps):
    """Each of `parts` contiguous shares of a, b (one a thread) copied back and forth reps
    times, each word xor the repeat's index: reps x (read n + write n) words. Unsigned indices
    (a signed one makes numba test for negative indices, and the loop ran scalar: 20 GB/s from
    L2); the xor so that the compiler can neither drop nor merge repeats (a plain back-and-forth
    copy read an impossible 756 GB/s from L2)."""
    n = a.shape[0]
    for p in nb.prange(parts):
        i0, i1 = np.uint64(p * n // parts), np.uint64((p + 1) * n // parts)
        for r in range(reps):
            k = np.uint64(r)
            if r % 2 == 0:
                for i in range(i0, i1):
                    b[i] = a[i] ^ k
            else:
                for i in range(i0, i1):
                    a[i] = b[i] ^ k


@nb.njit(cache=True)
def chain(n, x):
    """n links of the dependent chain x += x >> 17 (2 cycles a link)."""
    for _ in range(n):
        x += x >> np.uint64(17)
    return x


def copy_bandwidth(ws_bytes: float, threads: int, repeats: int = 7, moved: float = 4e8) -> tuple:
    """(median, best) copy bandwidth in bytes/s (read + write) of a working set of ws_bytes
    (two arrays of ws_bytes / 2) on `threads` numba threads, each call moving about `moved` bytes."""
    nb.set_num_threads(threads)
    n = max(threads * 64, int(ws_bytes // 16))
    a = np.ones(n, np.uint64)
    b = np.empty_like(a)
    reps = max(2, int(moved / (16 * n)) // 2 * 2)
    copy_rep(a, b, threads, 2)
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        copy_rep(a, b, threads, reps)
        ts.append(time.perf_counter() - t0)
    work = 16.0 * n * reps
    return work / float(np.median(ts)), work / float(np.min(ts))


def clock_hz(links: int = 10 ** 6, repeats: int = 60) -> float:
    """Core clock (Hz) from the fastest of `repeats` timed dependent chains of `links` links
    (each well under a scheduler time slice, so that the fastest ran uninterrupted on a shared
    machine)."""
    chain(1000, np.uint64(3))
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        chain(links, np.uint64(3))
        ts.append(time.perf_counter() - t0)
    return 2.0 * links / min(ts)


def instruction_rate(ops_per_word: float, clock: float, bits: int, pipes: int = VECTOR_PIPES) -> float:
    """Upper bound on 64-bit words a second of a kernel of ops_per_word vector-ALU ops (see the
    module docstring: AVX-512 fuses at most two binary ops an instruction)."""
    instructions = ops_per_word / 2 if bits >= 512 else ops_per_word
    return clock * pipes * (bits // 64) / instructions


def bound(rate: float, bytes_per_site: float, sites_per_word: int, level: str, copy_bw: float,
          ops_per_word: float, clock: float, bits: int, pipes: int = VECTOR_PIPES, cores: int = 1) -> dict:
    """The roofline of one row: rate (sites/s) against the memory bound of its level (copy_bw
    B/s over bytes_per_site, measured on the row's threads) and the instruction bound of `cores`
    cores; the tighter one, named, and the fraction."""
    memory = copy_bw / bytes_per_site
    instr = instruction_rate(ops_per_word, clock, bits, pipes) * sites_per_word * cores
    name, b = (f"{level} copy", memory) if memory <= instr else ("instruction", instr)
    return dict(bound=name, bound_per_s=b, memory_bound_per_s=memory, instruction_bound_per_s=instr,
                fraction_of_bound=rate / b, level=level, copy_GB_per_s=copy_bw / 1e9, instruction_cores=cores)


def usable_cpus() -> int:
    """The CPUs this process may run on (its affinity mask; os.cpu_count() where there is none)."""
    import os
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


class Machine:
    """The numbers the bounds need, measured once a benchmark run: clock, SIMD width, caches,
    and copy bandwidths by (working set, threads), memoised."""

    def __init__(self, quick: bool = False):
        self.quick = quick
        self.clock = clock_hz(repeats=20 if quick else 60)
        self.bits = simd_bits()
        self.cache = caches()
        self._bw, self._samples = {}, {}

    def copy(self, ws_bytes: float, threads: int, again: bool = False) -> tuple:
        """(median, best) copy bandwidth of a working set on `threads` threads, measured once, or
        once more with `again` (a sample before a kernel's timing and one after it, so that the
        bound's repeats bracket the kernel's: on a shared machine one short burst of copies can
        fall in a slow moment, and a bound must hold for the whole run). The best and the median
        kept are those of the sample with the higher best."""
        key = (int(ws_bytes), threads)
        if key not in self._bw or again:
            m = copy_bandwidth(ws_bytes, threads, 5 if self.quick else 9,
                               3e7 if self.quick else max(2e8, 4 * ws_bytes))
            self._samples[key] = self._samples.get(key, 0) + 1
            if key not in self._bw or m[1] > self._bw[key][1]:
                self._bw[key] = m
        return self._bw[key]

    def sample(self, ws_bytes: float, threads: int) -> None:
        """A copy sample of this working set now (call it before timing a kernel on it)."""
        self.copy(ws_bytes, threads, again=True)

    def bound(self, rate, bytes_per_site, ws_bytes, threads, kernel, sites_per_word=64) -> dict:
        level = level_of(ws_bytes, threads, self.cache)
        med, best = self.copy(ws_bytes, threads, again=True)
        out = bound(rate, bytes_per_site, sites_per_word, level, best, OPS[kernel], self.clock, self.bits,
                    cores=min(threads, usable_cpus()))
        out["copy_median_GB_per_s"] = med / 1e9
        return out

    def notes(self) -> list:
        c = ", ".join(f"{k} {v[0] / 2 ** 20:g} MiB (shared by {v[1]})" for k, v in sorted(self.cache.items()))
        bws = "; ".join(f"{ws / 2 ** 20:.3g} MiB x {t} thread(s): {v[1] / 1e9:.1f} GB/s (median {v[0] / 1e9:.1f}; "
                        f"best of {self._samples.get((ws, t), 1)} samples)"
                        for (ws, t), v in sorted(self._bw.items()))
        return [f"roofline: the tighter of the memory bound (the copy bandwidth, fastest of repeats, of the "
                f"level the working set fits in, measured by a copy of the same working set on the same "
                f"threads, sampled before and after the kernel's timing, the best kept) and the instruction "
                f"bound (ops per word x 2 / ternary logic, {VECTOR_PIPES} vector pipes a core times the row's "
                f"cores (its threads, at most {usable_cpus()} CPUs), "
                f"{self.bits // 64} lanes from the CPU flags, clock {self.clock / 1e9:.2f} GHz "
                f"from a timed dependent shift-add chain); bound names it, fraction_of_bound = rate / bound",
                f"caches (sysfs): {c or 'unknown'}; ops per word: " + ", ".join(f"{k} {v:g}" for k, v in OPS.items()),
                f"copy bandwidths (read + write) by working set: {bws}"]
