"""The computing automata (partival.reference.automata): rule tables, the look-up-table engine against
the bit-packed one, the HPP correspondence with partival.reference.lattice_gas, reversibility, the
billiard-ball walls, bad input. The cases (cases/automata/) check the published values and the
peers."""
import shutil

import numpy as np
import pytest

from partival.reference import automata as A
from partival.reference import lattice_gas as lg
from partival.reference import scene as S
from partival.reference.automata import bitpack as B
from partival.reference.automata import correspond as C
from partival.reference.automata import engine as E
from partival.reference.automata import lut as L
from partival.reference.automata import patterns as P
from partival.reference.automata import rules as R
from partival.reference.preflight import check_resources
from partival.reference.schema import SceneError
from partival.validate.observables import observe


def scene(pattern="soup", rule="life", n=64, ny=None, boundary="torus", steps=10, **over):
    raw = {"case": {"method": "automata", "title": "t"},
           "geometry": {"nx": n, "ny": ny or n, "boundary": boundary},
           "initial": {"pattern": pattern, "seed": 1},
           "time": {"steps": steps},
           "effects": {"rule": {"model": rule}}}
    for key, value in over.items():
        table, name = key.split("__")
        raw.setdefault(table, {})[name] = value
    return S.from_dict(raw, "<test>")


# --- rules ------------------------------------------------------------------------------------

@pytest.mark.parametrize("text,bs", [("B3/S23", ({3}, {2, 3})), ("b3s23", ({3}, {2, 3})),
                                     ("23/3", ({3}, {2, 3})), ("B36/S23", ({3, 6}, {2, 3})),
                                     ("B2/S", ({2}, set())), ("B/S012345678", (set(), set(range(9))))])
def test_rule_strings_parse(text, bs):
    assert R.parse_rule(text) == (frozenset(bs[0]), frozenset(bs[1]))


@pytest.mark.parametrize("bad", ["B9/S23", "B3/S2x", "life", "B33/S23", "", "S23/B3", "B3S23/"])
def test_malformed_rules_are_scene_errors(bad):
    with pytest.raises(SceneError) as e:
        A.System(scene(**{"effects__rule": {"model": "life", "rule": bad}}))
    assert e.value.key == "effects.rule.rule"


def test_moore_table_is_the_count_rule():
    t = R.moore_table({3}, {2, 3})
    rng = np.random.default_rng(0)
    for idx in rng.integers(0, 512, 200):
        bits = [(idx >> k) & 1 for k in range(9)]
        n = sum(bits) - bits[4]
        assert t[idx] == (n in (2, 3) if bits[4] else n == 3), idx


@pytest.mark.parametrize("table", [R.bbm_table(), R.hpp_table()])
def test_margolus_tables_are_involutions(table):
    assert np.array_equal(R.inverse(table)[table], np.arange(len(table)))
    assert np.array_equal(table[table], np.arange(len(table))), "each block rule is its own inverse"


def test_walls_are_margolus_particles_where_walls_are_well_formed():
    """A block touching a wall that holds two or more wall cells other than a lone diagonal
    pair is unchanged by Margolus's one-bit rule too: the wall bit only makes walls explicit."""
    t, checked = R.bbm_table(), 0
    for w in range(1, 16):
        if bin(w).count("1") < 2 or w in R.DIAGONALS:
            continue
        for b in range(16):
            if b & w:
                continue
            out = t[b | (w << 4)]
            assert (out >> 4) == w and (out & 15) | w == R.bbmca_block(b | w), (b, w)
            checked += 1
    assert checked == 25  # 4 side pairs x 4 + 4 triples x 2 + the full block
    with pytest.raises(ValueError):
        R.inverse(np.zeros(16, np.uint8))


# --- the bit-packed engine equals the look-up table -------------------------------------------

@pytest.mark.parametrize("rule", ["B3/S23", "B36/S23", "B2/S", "B3678/S34678", "B1357/S02468"])
def test_bitpacked_equals_lut_on_a_torus(rule):
    births, survivals = R.parse_rule(rule)
    table = R.moore_table(births, survivals)
    cells = P.soup((96, 192), 0.4, np.random.default_rng(7))
    ref = cells.copy()
    sys_ = A.System(scene(n=192, ny=96, **{"effects__rule": {"model": "life", "rule": rule}}))
    for threads in (1, 2):
        fast = E.BitEngine(sys_, cells.copy(), threads=threads)
        ref = cells.copy()
        for g in range(1, 121):
            ref = L.moore_step(ref, table)
            if g % 40 == 0:
                fast.advance(40)
                assert np.array_equal(fast.state()[0], ref), f"{rule}, {threads} threads, generation {g}"


@pytest.mark.parametrize("ny, nx", [(23, 64), (17, 128), (40, 192), (9, 64), (300, 256), (3, 64), (1, 128),
                                    (7, 512), (1, 512), (70, 1024), (10, 1536), (131, 2048), (5, 2560)])
def test_life_kernel_equals_the_general_rule_kernel(ny, nx):
    """The B3/S23 kernel equals the general born/keep-mask kernel, itself equal to the table:
    the groups of four rows (nx not a multiple of 512) for one-word rows, heights not a multiple
    of four (the rows left over go one at a time), fewer rows than a group; the sweep down the
    rows in vectors of 8 words (nx a multiple of 512) for rows of 1, 2, 3, 4 and 5 vectors (one
    strip, one of two, a strip of two and one of one, ...), heights below and across a sub-band
    and not a multiple of the three-row unrolling; and 2 and 3 threads (bands of rows, the
    barrier between generations inside the compiled loop)."""
    born, keep, special = B.rule_masks({3}, {2, 3})
    assert special
    cells = P.soup((ny, nx), 0.4, np.random.default_rng(ny))
    a = B.pack(cells)
    ref = B.run_serial(a.copy(), np.empty_like(a), 9, born, keep, False)[0]
    ref_lut = cells.copy()
    for _ in range(9):
        ref_lut = L.moore_step(ref_lut, R.moore_table({3}, {2, 3}))
    assert np.array_equal(B.unpack(ref), ref_lut)
    fast = B.run_serial(a.copy(), np.empty_like(a), 9, born, keep, True)[0]
    assert np.array_equal(fast, ref)
    for threads in (2, 3):  # 3: more threads than this machine's cores, spinning then yielding
        if ny >= 2 * threads:
            shared = B.run_threaded(a.copy(), np.empty_like(a), 9, born, keep, True, threads)[0]
            assert np.array_equal(shared, ref), threads


@pytest.mark.parametrize("nx", [64, 128, 512, 1024, 1536])
@pytest.mark.parametrize("special", [True, False])
def test_row_ends_wrap_through_the_rotated_ghost_words(nx, special):
    """Column-strided words: column x is bit x // nw of data word x % nw, so the columns
    x = b nw - 1 | b nw (the torus seam nx - 1 | 0 for b = 0 or 64, and the row's middle for
    b = 32) meet only through the ghost words, the end words rotated by one bit (for nx = 64
    both ghosts are the one word itself; from nx = 512 the vector sweep writes them from its
    registers, the first vector's first word and the last one's last). Blinkers across the torus seam (two placements) and
    across the middle seam oscillate as on the table, keeping 3 cells; so do random cells in
    the two column pairs at the row's ends, for the B3/S23 kernel and the general one."""
    born, keep, _ = B.rule_masks({3}, {2, 3})
    table = R.moore_table({3}, {2, 3})
    for cols in ([nx - 1, 0, 1], [nx - 2, nx - 1, 0], [nx // 2 - 1, nx // 2, nx // 2 + 1]):
        cells = np.zeros((8, nx), np.uint8)
        cells[4, cols] = 1
        a = B.pack(cells)
        nw = nx // 64
        assert a[4, 0] == (a[4, nw] << np.uint64(1)) | (a[4, nw] >> np.uint64(63))
        assert a[4, nw + 1] == (a[4, 1] >> np.uint64(1)) | (a[4, 1] << np.uint64(63))
        ref, x = cells, a
        for g in range(1, 5):
            ref = L.moore_step(ref, table)
            x = B.run_serial(x, np.empty_like(x), 1, born, keep, special)[0]
            assert np.array_equal(B.unpack(x), ref), (cols, g)
            assert B.popcount(x) == 3
    cells = P.soup((12, nx), 0.5, np.random.default_rng(nx))
    cells[:, 2:nx - 2] = 0  # live cells only in the two column pairs at the row ends
    ref, x = cells, B.pack(cells)
    for g in range(6):
        ref = L.moore_step(ref, table)
        x = B.run_serial(x, np.empty_like(x), 1, born, keep, special)[0]
        assert np.array_equal(B.unpack(x), ref), g


def test_bitpacked_equals_lut_on_the_growing_plane():
    out = {}
    for impl in ("lut", "bitpacked"):
        sc = scene("r_pentomino", n=64, boundary="plane", steps=300, time__implementation=impl,
                   time__sample_every=50)
        tr = A.simulate(sc)
        out[impl] = (tr.fields["population"], A.crop(tr.fields["cells"], tr.fields["origin"])[1:])
        assert observe("cells_digest", tr, sc) == observe("cells_digest", A.simulate(sc), sc)
    assert np.array_equal(out["lut"][0], out["bitpacked"][0])
    assert out["lut"][1] == out["bitpacked"][1]


def test_glider_wraps_round_a_torus():
    """On an n x n torus the glider comes back to its start after 4 n generations, exactly."""
    sc = scene("glider", n=64, steps=256, time__implementation="bitpacked", time__sample_every=64)
    tr = A.simulate(sc)
    start = A.initial_cells(sc, A.System(sc))[0]
    assert np.array_equal(tr.fields["cells"], start)
    half = A.simulate(scene("glider", n=64, steps=128)).fields["cells"]
    assert not np.array_equal(half, start), "half way round it is elsewhere"


def test_pack_round_trip():
    for nx in (64, 192):
        c = P.soup((5, nx), 0.5, np.random.default_rng(1))
        w = B.pack(c)
        assert w.shape == (5, nx // 64 + 2)
        assert np.array_equal(B.unpack(w), c)
        assert B.popcount(w) == c.sum()
        nw = nx // 64
        x = np.arange(nx)  # column x: bit x // nw of word 1 + x % nw
        assert np.array_equal((w[:, 1 + x % nw] >> (x // nw).astype(np.uint64)) & np.uint64(1), c)


@pytest.mark.parametrize("name", sorted(P.NAMED))
def test_rle_round_trip(name):
    pat = P.named(name)
    assert np.array_equal(P.parse_rle(P.to_rle(pat)), pat)


# --- HPP: the Margolus rule is partival.reference.lattice_gas's HPP --------------------------------------

def test_margolus_hpp_is_the_lattice_gas_hpp_bit_for_bit():
    raw = {"case": {"method": "lattice_gas", "title": "t"},
           "geometry": {"lattice": "square", "nx": 64, "ny": 64},
           "initial": {"d": 0.3}, "time": {"steps": 1}, "effects": {"collision": {"model": "hpp"}}}
    gas = lg.LutEngine(lg.System(S.from_dict(raw, "<hpp>")), None, 0)
    gas.cells = np.random.default_rng(3).integers(0, 16, (64, 64), dtype=np.uint8)
    table = R.hpp_table()
    marg = [C.to_margolus(gas.cells, s) for s in (0, 1)]
    for t in range(150):
        gas.advance(t, 1)
        got = np.zeros_like(gas.cells)
        for s in (0, 1):
            marg[s] = L.margolus_step(marg[s], table, (C.phase0(s) + t) % 2, 1)
            part, consistent = C.from_margolus(marg[s], s, t + 1)
            assert consistent, "the (n, n)-shifted images of a site must agree"
            got |= part
        assert np.array_equal(got, gas.cells), f"step {t + 1}"


# --- reversibility and information ---------------------------------------------------------------

def _life_successor_codes(n=4):
    """Life on an n x n torus from every state, by integer neighbour counts (independent of
    the table engine)."""
    codes = np.arange(2 ** (n * n), dtype=np.int64)
    bit = lambda j, i: (codes >> ((j % n) * n + i % n)) & 1
    out = np.zeros_like(codes)
    for j in range(n):
        for i in range(n):
            cnt = sum(bit(j + dj, i + di) for dj in (-1, 0, 1) for di in (-1, 0, 1) if dj or di)
            alive = bit(j, i)
            out |= (((cnt == 3) | ((alive == 1) & (cnt == 2))).astype(np.int64)) << (j * n + i)
    return out


def test_life_is_not_injective_on_a_4x4_torus():
    sc = scene("all_states", n=4, steps=1)
    tr = A.simulate(sc)
    assert np.array_equal(tr.fields["successors"], _life_successor_codes())
    distinct = len(np.unique(tr.fields["successors"]))
    assert distinct == 17879, distinct
    assert observe("gardens_of_eden", tr, sc) == 2 ** 16 - 17879
    assert observe("information_loss_bits", tr, sc) > 4


@pytest.mark.parametrize("rule", ["bbm", "hpp"])
def test_margolus_rules_reverse_exactly_on_the_plane(rule):
    sc = scene("soup", rule=rule, n=32, boundary="plane", steps=120, time__reverse=True,
               initial__density=0.3)
    tr = A.simulate(sc)
    assert observe("forward_change", tr, sc) > 0
    assert observe("reversal_mismatch", tr, sc) == 0
    assert observe("ball_drift", tr, sc) == 0


def test_gate_streams_read_every_truth_table_row():
    for a, b in [([1, 1, 0], [0, 1, 1]), ([0], [0])]:
        cells, info = A.bbm.interaction_gate(a, b, 16)
        sc = scene("interaction_gate", rule="bbm", n=cells.shape[1], ny=cells.shape[0],
                   steps=info["read_step"], initial__a=a, initial__b=b)
        tr = A.simulate(sc)
        assert observe("gate_errors", tr, sc) == 0, (a, b)


def test_a_wrong_read_time_is_seen():
    """The judge is not blind: read before the outputs have left the gate, it counts errors."""
    cells, info = A.bbm.interaction_gate([1, 1], [1, 0], 16)
    sc = scene("interaction_gate", rule="bbm", n=cells.shape[1], ny=cells.shape[0], steps=20,
               initial__a=[1, 1], initial__b=[1, 0])
    assert observe("gate_errors", A.simulate(sc), sc) > 0


# --- bad input and resources ----------------------------------------------------------------------

@pytest.mark.parametrize("over,key", [
    (dict(rule="bbm", time__implementation="bitpacked"), "time.implementation"),
    (dict(n=100, time__implementation="bitpacked"), "geometry.nx"),
    (dict(rule="hpp", n=63), "geometry.nx"),
    (dict(boundary="plane", **{"effects__rule": {"model": "life", "rule": "B03/S23"}}), "effects.rule.rule"),
    (dict(time__reverse=True), "time.reverse"),
    (dict(pattern="glider", rule="bbm"), "initial.pattern"),
    (dict(pattern="interaction_gate"), "initial.pattern"),
    (dict(pattern="all_states", n=8), "initial.pattern"),
    (dict(pattern="gosper_gun", n=16), "geometry.nx"),
    (dict(pattern="rle", initial__rle="3o$q!"), "initial.rle"),
    (dict(pattern="interaction_gate", rule="bbm", initial__a=[1, 0], initial__b=[1]), "initial.a"),
    (dict(pattern="interaction_gate", rule="bbm", initial__spacing=17), "initial.spacing"),
    (dict(pattern="interaction_gate", rule="bbm", n=64), "geometry.nx"),
    (dict(time__implementation="bitpacked", time__tile_rows=8), "time.tile_generations"),
    (dict(time__implementation="bitpacked", time__tile_generations=4), "time.tile_rows"),
    (dict(time__tile_rows=8, time__tile_generations=4), "time.tile_rows"),  # blocking on 'lut'
    (dict(time__implementation="bitpacked", time__tile_rows=65, time__tile_generations=4), "time.tile_rows"),
    (dict(time__implementation="bitpacked", time__tile_rows=8, time__tile_generations=10 ** 9),
     "time.tile_generations"),
])
def test_bad_input_is_refused_before_running(over, key):
    args = dict(over)
    with pytest.raises(SceneError) as e:
        sc = scene(**{k: v for k, v in args.items()})
        A.preflight(sc)
    assert e.value.key == key, str(e.value)


def test_a_scene_without_a_rule_is_refused():
    raw = {"case": {"method": "automata", "title": "t"}, "geometry": {"nx": 64, "ny": 64},
           "initial": {"pattern": "soup"}, "time": {"steps": 1}}
    with pytest.raises(SceneError) as e:
        A.System(S.from_dict(raw, "<t>"))
    assert e.value.key == "effects.rule"


def test_resources_scale_and_refuse(monkeypatch):
    small, big = A.resources(scene(n=64)), A.resources(scene(n=4096, time__implementation="bitpacked"))
    assert small.bytes == pytest.approx(16 * 64 * 64)  # the LUT engine: 16 B a cell (measured 14)
    # a soup's float64 draw, 10 B a cell, outweighs the bit-packed engine's 1 B a cell unpacked
    # + two buffers of 64 + 2 (ghost) words a row
    assert big.bytes == pytest.approx(10 * 4096 ** 2)
    glider = A.resources(scene("glider", n=4096, time__implementation="bitpacked"))
    assert glider.bytes == pytest.approx(2 * 4096 ** 2)  # the uint8 initial cells and their copy
    plane = A.resources(scene(boundary="plane", steps=1000))
    assert plane.bytes > 12 * (64 + 2000) ** 2 and plane.keys[0] == "geometry.nx"
    monkeypatch.setenv("PARTIVAL_MEMORY_BUDGET", "1M")
    with pytest.raises(SceneError) as e:
        check_resources(scene(n=1024), A.resources(scene(n=1024)))
    assert e.value.key == "geometry.nx"


# --- Golly's coordinates (the adapter's calibration), when bgolly is installed -------------------

@pytest.mark.skipif(not shutil.which("bgolly"), reason="bgolly not installed (Debian package golly)")
@pytest.mark.parametrize("boundary", ["torus", "plane"])
def test_golly_positions_round_trip(boundary):
    from partival.validate.adapters import golly
    sc = scene("rle", n=64, boundary=boundary, steps=0, initial__rle="3o$o$bo!", initial__x=5,
               initial__y=40)
    ref, peer = A.simulate(sc), golly.ADAPTER.run(sc)
    assert observe("cells_digest", ref, sc) == observe("cells_digest", peer, sc)


def test_absent_peers_are_n_a_with_the_reason(monkeypatch):
    from partival.validate.adapters import golly, lifelib_engine
    from partival.validate.runner import run_case
    from partival.validate import cases
    monkeypatch.setattr(golly, "bgolly", lambda: None)
    monkeypatch.setattr(lifelib_engine.importlib.util, "find_spec", lambda name: None)
    sc = cases.load("automata.gosper_gun", quick=True)
    for engine, why in (("golly", "bgolly not found"), ("lifelib", "python-lifelib is not installed")):
        row = run_case(sc, engine)
        assert row["status"] == "n/a" and why in row["error"], row


def test_lifelib_without_a_compiler_is_n_a_for_an_uncompiled_rule(monkeypatch):
    """lifelib compiles each rule with g++ on its first use: with no g++, a rule not compiled yet
    is n/a with the reason (not an engine error), and a compiled one still runs."""
    from partival.validate import cases
    from partival.validate.adapters import lifelib_engine
    from partival.validate.runner import run_case
    if lifelib_engine.available():
        pytest.skip(lifelib_engine.available())
    assert lifelib_engine.compiled("b3s23") or shutil.which("g++")
    monkeypatch.setattr(lifelib_engine.shutil, "which", lambda name: None)
    monkeypatch.setattr(lifelib_engine, "compiled", lambda rule: False)
    row = run_case(cases.load("automata.gosper_gun", quick=True), "lifelib")
    assert row["status"] == "n/a" and "no g++" in row["error"] and "b3s23" in row["error"], row
    assert "no g++" in lifelib_engine.missing_compiler("b36s23")


def test_peers_say_what_they_cannot_run():
    from partival.validate.adapters import golly, lifelib_engine
    if lifelib_engine.available() is None:  # None: installed (else the reason)
        long_torus = scene(n=64, steps=100)
        assert "3 x 3 tiling" in lifelib_engine.ADAPTER.supports(long_torus)
        assert "Margolus" in lifelib_engine.ADAPTER.supports(scene(rule="bbm"))
    if golly.bgolly():
        assert "final state" in golly.ADAPTER.supports(scene(time__reverse=True, rule="bbm"))
        assert "HPP" in golly.ADAPTER.supports(scene(rule="hpp"))


def test_benchmark_pieces_run():
    """The benchmark's parts work (no time is asserted): the identity check, the rows."""
    from partival.validate.benchmarks import automata as bench
    assert bench.check_identity()
    rows, cells = bench.life_rows(256, 4, [1, 2], 1)
    rows += bench.margolus_rows(64, 2) + [bench.golly_row(cells, 2, 4)]
    for r in rows:
        assert r.get("cell_updates_per_s", 1) > 0 and r["model"] and r["engine"]


def test_two_run_observables_see_a_difference():
    sc = scene(n=64, steps=20)
    a, b = A.simulate(sc), A.simulate(sc.override({"initial.seed": 2}))
    assert observe("cells_differing", a, sc, a) == 0 and observe("population_differences", a, sc, a) == 0
    assert observe("cells_differing", a, sc, b) > 0 and observe("population_differences", a, sc, b) > 0


@pytest.mark.parametrize("rule", ["life", "highlife"])
@pytest.mark.parametrize("threads", [1, 2])
def test_temporal_blocking_equals_plain_generations(rule, threads):
    """Life's temporal blocking (kernels.tiles_pass: tiles of rows, several generations a pass, a
    shrinking halo) gives the plain generations' states bit for bit: tiles that wrap around the
    torus, a short last tile, tiles taller than the lattice, passes that end mid-call."""
    from partival.reference.automata import bitpack as K

    cells = P.soup((40, 128), 0.5, np.random.default_rng(4))
    born, keep, special = K.rule_masks(*{"life": ((3,), (2, 3)), "highlife": ((3, 6), (2, 3))}[rule])
    ref = K.run_serial(K.pack(cells), K.spare(K.pack(cells)), 53, born, keep, special, None)[0]
    for blocking in ((5, 3), (7, 8), (64, 4)):
        a = K.pack(cells)
        run = K.run_threaded if threads > 1 else K.run_serial
        args = (threads,) if threads > 1 else ()
        a, b = run(a, K.spare(a), 30, born, keep, special, *args, blocking=blocking)
        a, b = run(a, b, 23, born, keep, special, *args, blocking=blocking)
        assert np.array_equal(a, ref), f"states differ with blocking {blocking}"


@pytest.mark.parametrize("threads", [1, 2])
def test_vector_strided_tiles_equal_plain_generations(threads):
    """B3/S23 where nx is a multiple of 4096 blocks in vector-strided tiles (kernels.tile_life:
    rows transposed in and out by 8 x 8 blocks, ghost vectors): the plain generations' states
    bit for bit, with tiles that wrap around the torus, a short last tile, tiles taller than
    the lattice, passes that end mid-call; 4096 and 8192 columns (one and two transposed blocks
    a row)."""
    from partival.reference.automata import bitpack as K

    born, keep, special = K.rule_masks((3,), (2, 3))
    for ny, nx in ((23, 4096), (12, 8192)):
        cells = P.soup((ny, nx), 0.5, np.random.default_rng(nx + ny))
        ref = K.run_serial(K.pack(cells), K.spare(K.pack(cells)), 21, born, keep, special, None)[0]
        for blocking in ((5, 3), (4, 8), (40, 4)):
            a = K.pack(cells)
            x, _ = K._tiles(a, *blocking, special)
            assert x.shape[1] == a.shape[1] + 14 and x.ctypes.data % 64 == 0  # the vector-strided path
            for sp in (special, False):  # the memory estimate's bytes are the buffers' (both layouts)
                assert K.tiles_nbytes(a.shape[1] - 2, *blocking, sp, 3) == 3 * 2 * K._tiles(a, *blocking, sp)[0].nbytes
            run = K.run_threaded if threads > 1 else K.run_serial
            args = (threads,) if threads > 1 else ()
            a, b = run(a, K.spare(a), 13, born, keep, special, *args, blocking=blocking)
            a, b = run(a, b, 8, born, keep, special, *args, blocking=blocking)
            assert np.array_equal(a, ref), f"states differ at {ny} x {nx} with blocking {blocking}"


def test_the_sweep_beyond_the_caches_prefetches_and_writes_the_same_rows():
    """A lattice beyond kernels.PREFETCH_ABOVE (both buffers) takes the strips that prefetch the
    next sub-band (hints only, none past the band's last row): the same rows as the row groups,
    for the whole lattice, a band ending at its last row and one ending inside it."""
    from partival.reference.automata import kernels as K

    nx = 16384
    nw = nx // 64
    ny = K.PREFETCH_ABOVE // (16 * (nw + 2)) + 3
    assert 16 * ny * (nw + 2) > K.PREFETCH_ABOVE
    a = np.random.default_rng(5).integers(0, 2 ** 64, size=(ny, nw + 2), dtype=np.uint64)  # every bit
    one, s63 = np.uint64(1), np.uint64(63)
    a[:, 0] = (a[:, nw] << one) | (a[:, nw] >> s63)
    a[:, nw + 1] = (a[:, 1] >> one) | (a[:, 1] << s63)
    for j0, j1 in ((0, ny), (ny - K.SUBBAND - 5, ny), (3, 2 * K.SUBBAND + 4)):
        fast, rows = np.full_like(a, 7), np.full_like(a, 7)
        K.band_life(a, fast, j0, j1)
        K.band_rows(a, rows, j0, j1)
        assert np.array_equal(fast, rows), (j0, j1)


@pytest.mark.parametrize("ny, nx", [(9, 512), (70, 1024), (200, 1536), (67, 2048)])
def test_vector_sweep_equals_the_row_groups_on_any_band_of_rows(ny, nx):
    """kernels.band_life's sweep down the rows (nx a multiple of 512) writes exactly the rows
    j0 <= j < j1 that the loop-vectorised row groups (band_rows) write, ghosts included, for bands
    that start or end inside a sub-band (SUBBAND rows) or the three-row unrolling, that wrap at the
    lattice's first and last rows, and leaves every other row as it was: the threads and the
    temporal-blocking tiles run it on such bands."""
    from partival.reference.automata import kernels as K

    a = B.pack(P.soup((ny, nx), 0.5, np.random.default_rng(nx + ny)))
    assert (a.shape[1] - 2) % 8 == 0
    bands = {(0, ny), (1, ny - 1), (0, 1), (ny - 1, ny), (ny // 3, ny // 3 + 5), (2, min(ny, K.SUBBAND + 3))}
    for j0, j1 in sorted(bands):
        fast, rows = np.full_like(a, 7), np.full_like(a, 7)
        K.band_life(a, fast, j0, j1)
        K.band_rows(a, rows, j0, j1)
        assert np.array_equal(fast, rows), (j0, j1)
        assert (fast[:j0] == 7).all() and (fast[j1:] == 7).all(), (j0, j1)
