"""The roofline of the CA and lattice-gas benchmarks (partival.validate.benchmarks.roofline): the
level a working set fits in, the instruction bound, and the choice of the tighter bound, whose
fraction is then <= 1 for any rate below both (the logic; no time is measured or asserted)."""
import numpy as np
import pytest

from partival.validate.benchmarks import roofline as R

CACHE = {"L1": (48 * 2 ** 10, 1), "L2": (2 ** 20, 1), "L3": (32 * 2 ** 20, 2)}


@pytest.mark.parametrize("ws, threads, level", [
    (32 * 2 ** 10, 1, "L1"), (512 * 2 ** 10, 1, "L2"), (1.5 * 2 ** 20, 1, "L3"), (1.5 * 2 ** 20, 2, "L2"),
    (4 * 2 ** 20, 2, "L3"), (32 * 2 ** 20, 2, "L3"), (64 * 2 ** 20, 1, "DRAM"), (400 * 2 ** 20, 2, "DRAM")])
def test_level_of_working_set(ws, threads, level):
    assert R.level_of(ws, threads, CACHE) == level


def test_simd_width_from_flags():
    assert R.simd_bits({"avx2", "avx512f"}) == 512
    assert R.simd_bits({"avx2", "sse2"}) == 256
    assert R.simd_bits({"sse2"}) == 128


def test_instruction_bound_counts_ternary_logic():
    """AVX-512: at most two binary ops an instruction; narrower SIMD: one."""
    assert R.instruction_rate(20, 3e9, 512) == pytest.approx(3e9 * R.VECTOR_PIPES * 8 / 10)
    assert R.instruction_rate(20, 3e9, 256) == pytest.approx(3e9 * R.VECTOR_PIPES * 4 / 20)


@pytest.mark.parametrize("copy_bw, ops", [(20e9, 21.5), (400e9, 21.5), (90e9, 101), (1e12, 1.0)])
def test_tighter_bound_is_named_and_fraction_at_most_one(copy_bw, ops):
    clock, bits, bps = 3.5e9, 512, 0.25
    memory = copy_bw / bps
    instr = R.instruction_rate(ops, clock, bits) * 64
    for level in ("L2", "L3", "DRAM"):
        for rate in np.linspace(0.0, min(memory, instr), 7):
            b = R.bound(rate, bps, 64, level, copy_bw, ops, clock, bits)
            assert b["bound_per_s"] == min(memory, instr)
            assert b["bound"] == (f"{level} copy" if memory <= instr else "instruction")
            assert b["memory_bound_per_s"] == pytest.approx(memory)
            assert b["instruction_bound_per_s"] == pytest.approx(instr)
            assert 0.0 <= b["fraction_of_bound"] <= 1.0 + 1e-12


def test_instruction_bound_of_several_threads_counts_their_cores(monkeypatch):
    """n threads on n cores can issue n cores' worth (the bound of a 2-thread row is not one core's);
    threads beyond the CPUs this process may use add nothing."""
    one = R.bound(1e9, 0.25, 64, "L2", 1e15, 19, 3e9, 512)
    two = R.bound(1e9, 0.25, 64, "L2", 1e15, 19, 3e9, 512, cores=2)
    assert two["instruction_bound_per_s"] == pytest.approx(2 * one["instruction_bound_per_s"])
    assert (one["instruction_cores"], two["instruction_cores"]) == (1, 2)
    m = R.Machine.__new__(R.Machine)
    m.clock, m.bits, m.cache, m._bw = 3e9, 512, CACHE, {}
    monkeypatch.setattr(m, "copy", lambda ws, threads, again=False: (1e15, 1e15))
    monkeypatch.setattr(R, "usable_cpus", lambda: 2)
    rates = {t: m.bound(1e9, 0.25, 2 ** 20, t, "life")["instruction_bound_per_s"] for t in (1, 2, 4)}
    assert rates[2] == pytest.approx(2 * rates[1]) and rates[4] == pytest.approx(rates[2])


def test_copy_bound_sampled_again_keeps_the_best_sample(monkeypatch):
    """A copy bound sampled before a kernel's timing and again after it keeps the sample with the
    higher best (a slow moment during one burst of copies must not lower the bound); a plain
    lookup measures only once."""
    samples = iter([(5e10, 8e10), (9e10, 1.2e11), (4e10, 6e10)])
    monkeypatch.setattr(R, "copy_bandwidth", lambda *a, **k: next(samples))
    m = R.Machine.__new__(R.Machine)
    m.quick, m.clock, m.bits, m.cache, m._bw, m._samples = True, 3e9, 512, CACHE, {}, {}
    assert m.copy(2 ** 20, 1) == (5e10, 8e10)
    assert m.copy(2 ** 20, 1) == (5e10, 8e10)  # memoised
    m.sample(2 ** 20, 1)
    assert m.copy(2 ** 20, 1) == (9e10, 1.2e11)
    b = m.bound(1e11, 0.25, 2 ** 20, 1, "life")  # samples once more (6e10): the best stays
    assert b["copy_GB_per_s"] == pytest.approx(120.0) and m._samples[(2 ** 20, 1)] == 3
    assert "best of 3 samples" in m.notes()[2]


def test_every_kernel_has_an_operation_count():
    assert set(R.OPS) >= {"life", "fhp1", "hpp"}
    assert R.OPS["life"] == 19  # the count in partival.reference.automata.kernels' docstring (band_life)
    assert all(v > 0 for v in R.OPS.values())


def test_caches_read_from_sysfs():
    """On Linux the data caches of cpu0 are found, each (bytes, CPUs sharing it)."""
    c = R.caches()
    for level, (size, shared) in c.items():
        assert level in ("L1", "L2", "L3", "L4") and size > 0 and shared >= 1
