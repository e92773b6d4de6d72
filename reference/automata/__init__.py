"""Computing automata (chapter 10.3, 10.3.3): Conway's Game of Life and the billiard-ball
computer on one look-up-table engine.

"The update can be performed by using the bits at each site as an index into a look-up
table, so the architecture reduces to memory cycling through a look-up table (where the
sequence of the memory retrieval determines the lattice geometry)" (10.3.3). One engine
(partival.reference.automata.lut) reads a neighbourhood's bits into a table index; the rule is the
table and the order of the reads is the neighbourhood:

  life  Moore 3 x 3, any outer-totalistic rule 'B../S..' (Conway's B3/S23, Gardner 1970);
  bbm   Margolus 2 x 2 blocks with alternating origin, a ball bit and a wall bit per cell:
        Margolus's billiard-ball automaton (Margolus 1984; Toffoli & Margolus 1987 ch. 18);
  hpp   the HPP lattice gas written as a Margolus rule (Toffoli & Margolus 1987 ch. 12),
        equal bit for bit to partival.reference.lattice_gas's HPP (partival.reference.automata.correspond).

Life also has a bit-packed fast path, 64 cells per uint64 word in numba
(partival.reference.automata.kernels), equal to the table cell for cell. Boundaries: a torus, or the
unbounded plane (a torus with an empty border that grows, partival.reference.automata.engine).
Reversal: the Margolus rules are bijections, so `time.reverse` runs the inverse table back
over the same partitions in reverse order and must recover the initial state bit for bit.

Units: cells and generations (steps); the speed of light c is one cell a generation.
Coordinates: array row j (y, downwards as in RLE files), column i (x); the plane's cells are
reported with their origin, the plane coordinates of array cell [0, 0].
"""
from __future__ import annotations

import time as _time

import numpy as np

from .. import effects as fx
from ..integrators import check_sampling, time_fields
from ..preflight import Limit, Resources
from ..schema import Field, SceneError
from ..trajectory import Trajectory
from . import bbm, patterns as P, rules as R
from .bitpack import tiles_nbytes
from .engine import BitEngine, LutEngine

CIRCUITS = ("interaction_gate", "mirror")
PATTERNS = ("soup", "rle", "all_states") + tuple(P.NAMED) + CIRCUITS
MAX_ALL = 20  # cells of the lattice whose every state is enumerated (2^20 states)

METHOD = fx.method(
    "automata", "Computing automata: Life, the billiard-ball computer, HPP by look-up table",
    chapter="10.3, 10.3.3", stages=("rule",),
    sections={
        "geometry": {
            "nx": Field("int", doc="cells per row (a multiple of 64 for 'bitpacked'; even for a "
                        "Margolus rule); on the plane, the starting window", low=0),
            "ny": Field("int", doc="rows (even for a Margolus rule)", low=0),
            "boundary": Field("str", "torus", "periodic lattice, or the unbounded plane (the "
                              "lattice grows so that nothing reaches its edge)", ("torus", "plane")),
        },
        "initial": {
            "pattern": Field("str", doc="the initial state: a named Life pattern, an RLE text, a "
                             "random soup, every state of a small lattice, or a billiard-ball circuit",
                             choices=PATTERNS),
            "rle": Field("str", "", "RLE text of the pattern when pattern = 'rle'"),
            "density": Field("float", 0.5, "soup: probability that a cell is live (a ball)",
                             low=0.0, high=1.0, low_inclusive=True),
            "seed": Field("int", 0, "random seed of the soup", low=0, low_inclusive=True),
            "x": Field("int", -1, "column of the pattern's left edge (-1: centred)", low=-1,
                       low_inclusive=True),
            "y": Field("int", -1, "row of the pattern's top edge (-1: centred)", low=-1,
                       low_inclusive=True),
            "a": Field("ints", [1], "interaction gate: the bits of input stream A, one per slot",
                       low=0, low_inclusive=True, high=1),
            "b": Field("ints", [1], "interaction gate: the bits of input stream B", low=0,
                       low_inclusive=True, high=1),
            "spacing": Field("int", 16, "interaction gate: steps between the balls of a stream "
                             "(even)", low=8, low_inclusive=True),
        },
        "time": {
            "steps": Field("int", doc="generations (Margolus steps)", low=0, low_inclusive=True),
            **time_fields("sample_every"),
            "keep_states": Field("bool", False, "keep the sampled states (periods, displacements)"),
            "implementation": Field("str", "lut", "engine: the look-up table (every rule) or "
                                    "bit-packed Life (Moore rules)", ("lut", "bitpacked")),
            "threads": Field("int", 1, "numba threads of 'bitpacked'", low=0),
            "tile_rows": Field("int", 0, "temporal blocking of 'bitpacked' (kernels.tiles_pass; B3/S23 "
                               "tiles vector-strided where nx is a multiple of 4096): rows of a tile's "
                               "band, with tile_generations; 0 and 0: automatic (112 rows x 16 "
                               "generations beyond 32 MiB of lattice, else none)", low=0, low_inclusive=True),
            "tile_generations": Field("int", 0, "generations a pass of temporal blocking (see tile_rows)",
                                      low=0, low_inclusive=True),
            "reverse": Field("bool", False, "then run the time-reversed rule as many steps back "
                             "(Margolus rules)"),
            "phase": Field("int", 0, "Margolus partition of the first step: blocks start at "
                           "rows and columns = phase (mod 2)", choices=(0, 1)),
        },
    },
)


# --- the rules: one effect, its model is the table ------------------------------------------

@fx.term("automata", "rule", "life", stage="rule",
         params={"rule": Field("str", "B3/S23", "outer-totalistic rule B<births>/S<survivals>, "
                               "neighbour counts 0-8 (Conway's Life: B3/S23)")})
def life(p, system):
    """Outer-totalistic rule on the Moore neighbourhood, 512-entry table (Gardner 1970)."""
    try:
        births, survivals = R.parse_rule(p["rule"])
    except ValueError as e:
        raise SceneError(system["path"], "effects.rule.rule", str(e)) from None
    return dict(neighbourhood="moore", planes=1, births=births, survivals=survivals,
                table=R.moore_table(births, survivals), name=R.rule_string(births, survivals))


@fx.term("automata", "rule", "bbm", stage="rule")
def billiard(p, system):
    """Margolus's billiard-ball rule with a wall bit, 256-entry block table (Margolus 1984)."""
    return dict(neighbourhood="margolus", planes=2, table=R.bbm_table(), name="BBM")


@fx.term("automata", "rule", "hpp", stage="rule")
def hpp(p, system):
    """The HPP gas as a Margolus block rule, 16-entry table (Toffoli & Margolus 1987 ch. 12)."""
    return dict(neighbourhood="margolus", planes=1, table=R.hpp_table(), name="HPP")


# --- the system --------------------------------------------------------------------------------

class System:
    """The scene's rule, lattice and engine choice, every key checked (SceneError)."""

    def __init__(self, scene):
        g, tm, path = scene.geometry, scene.time, scene.path
        self.path = path
        self.terms = fx.build_terms(scene, {"path": path})
        if not self.terms:
            raise SceneError(path, "effects.rule", "an automaton needs its rule: add [effects.rule] "
                             "with a model", ("life", "bbm", "hpp"))
        rule = self.terms[0]
        self.model = rule.spec.model
        self.neighbourhood, self.planes, self.table = rule.neighbourhood, rule.planes, rule.table
        self.rule_name = rule.name
        self.births = getattr(rule, "births", frozenset()) if self.model == "life" else frozenset()
        self.survivals = getattr(rule, "survivals", frozenset()) if self.model == "life" else frozenset()
        self.plane = g["boundary"] == "plane"
        self.shape = (g["ny"], g["nx"])
        self.phase0 = tm["phase"]
        self.inverse = None
        self._check(scene)
        if self.neighbourhood == "margolus":
            self.inverse = R.inverse(self.table)

    def _check(self, scene):
        g, tm, ini, path = scene.geometry, scene.time, scene.initial, scene.path
        moore = self.neighbourhood == "moore"
        if tm["implementation"] == "bitpacked":
            if not moore:
                raise SceneError(path, "time.implementation", f"the bit-packed engine runs Moore (Life-"
                                 f"like) rules; {self.model!r} runs on 'lut'", ("lut", "bitpacked"))
            if g["nx"] % 64:
                raise SceneError(path, "geometry.nx", f"must be a multiple of 64 for 'bitpacked' "
                                 f"(64 cells a word), got {g['nx']}")
        rows, gens = tm["tile_rows"], tm["tile_generations"]
        if (rows == 0) != (gens == 0):
            raise SceneError(path, "time.tile_generations" if rows else "time.tile_rows",
                             f"temporal blocking needs both tile_rows and tile_generations (or neither: "
                             f"automatic), got {rows} and {gens}")
        if rows and tm["implementation"] != "bitpacked":
            raise SceneError(path, "time.tile_rows", "temporal blocking is a mode of 'bitpacked'; "
                             f"{tm['implementation']!r} has none", ("lut", "bitpacked"))
        for key, v in (("tile_rows", rows), ("tile_generations", gens)):
            if v > g["ny"]:  # a tile is tile_rows + 2 tile_generations rows: at most three lattices
                raise SceneError(path, f"time.{key}", f"at most geometry.ny = {g['ny']} rows, got {v}")
        if not moore and (g["nx"] % 2 or g["ny"] % 2):
            raise SceneError(path, "geometry.nx" if g["nx"] % 2 else "geometry.ny",
                             "a Margolus rule needs an even lattice (2 x 2 blocks)")
        if self.plane and moore and 0 in self.births:
            raise SceneError(path, "effects.rule.rule", f"{self.rule_name} has B0 (dead cells with no "
                             "live neighbour are born): the unbounded plane would fill; use a torus")
        if tm["reverse"] and moore:
            raise SceneError(path, "time.reverse", "an outer-totalistic rule has no inverse: states "
                             "with several predecessors exist (Life is not reversible); reversal runs "
                             "the Margolus rules bbm and hpp")
        p = ini["pattern"]
        if p in P.NAMED or p == "rle":
            if not moore:
                raise SceneError(path, "initial.pattern", f"{p!r} is a Life pattern; the {self.model!r} "
                                 "rule starts from", ("soup", "all_states") + CIRCUITS)
        if p in CIRCUITS and self.model != "bbm":
            raise SceneError(path, "initial.pattern", f"{p!r} is a billiard-ball circuit (rule 'bbm')")
        if p == "all_states":
            if self.plane or tm["implementation"] != "lut" or g["nx"] * g["ny"] > MAX_ALL:
                raise SceneError(path, "initial.pattern", f"'all_states' enumerates every state of a "
                                 f"small torus on 'lut': nx ny <= {MAX_ALL} cells, got "
                                 f"{g['nx']} x {g['ny']} on {g['boundary']} with {tm['implementation']!r}")
        if p in CIRCUITS:
            if len(ini["a"]) != len(ini["b"]) or any(v not in (0, 1) for v in list(ini["a"]) + list(ini["b"])):
                raise SceneError(path, "initial.a", "the input streams a and b are lists of 0/1 of "
                                 "equal length")
            if ini["spacing"] % 2:
                raise SceneError(path, "initial.spacing", "must be even (the Margolus partition)")


# --- initial state ------------------------------------------------------------------------------

def place(scene, shape, pat):
    """pat (h, w) put into a zero lattice `shape` at (initial.y, initial.x), centred when -1."""
    ini, path = scene.initial, scene.path
    h, w = pat.shape
    y = (shape[0] - h) // 2 if ini["y"] < 0 else ini["y"]
    x = (shape[1] - w) // 2 if ini["x"] < 0 else ini["x"]
    if y + h > shape[0] or x + w > shape[1] or y < 0 or x < 0:
        # blame the position when the user set it and the pattern would fit elsewhere
        wide = x + w > shape[1] or x < 0
        axis, size, at, room = ("x", "nx", ini["x"], shape[1] - w) if wide else ("y", "ny", ini["y"], shape[0] - h)
        moved = at >= 0 and room >= 0
        raise SceneError(path, f"initial.{axis}" if moved else f"geometry.{size}",
                         f"the pattern ({h} rows x {w} columns at row {y}, column {x}) does not fit the "
                         f"{shape[0]} x {shape[1]} lattice" + (f": initial.{axis} must be -1 (centred) or "
                                                                f"0 to {room}" if moved else ""))
    out = np.zeros(shape, np.uint8)
    out[y:y + h, x:x + w] = pat
    return out


def initial_cells(scene, system):
    """(cells, info): (ny, nx) uint8 (or (2^n, ny, nx) for 'all_states') and the circuit's
    layout (channels, read_step, ...) or {}."""
    ini, shape, p = scene.initial, system.shape, scene.initial["pattern"]
    if p == "soup":
        return P.soup(shape, ini["density"], np.random.default_rng(ini["seed"])), {}
    if p == "all_states":
        return P.all_states(*shape), {}
    if p in CIRCUITS:
        if p == "mirror":
            cells, info = bbm.mirror(ini["spacing"])
        else:
            cells, info = bbm.interaction_gate(list(ini["a"]), list(ini["b"]), ini["spacing"])
        if cells.shape[0] > shape[0] or cells.shape[1] > shape[1]:
            raise SceneError(scene.path, "geometry.nx", f"the {p} needs a lattice of at least "
                             f"{cells.shape[0]} rows x {cells.shape[1]} columns, got {shape[0]} x {shape[1]}")
        out = np.zeros(shape, np.uint8)
        out[:cells.shape[0], :cells.shape[1]] = cells
        return out, info
    try:
        pat = P.parse_rle(ini["rle"], fit=shape) if p == "rle" else P.named(p)
    except ValueError as e:
        raise SceneError(scene.path, "initial.rle", str(e)) from None
    return place(scene, shape, pat), {}


# --- running and sampling ------------------------------------------------------------------------

def make_engine(scene, system, cells):
    tm = scene.time
    if tm["implementation"] == "bitpacked":
        return BitEngine(system, cells, threads=tm["threads"],
                         blocking=(tm["tile_rows"], tm["tile_generations"]) if tm["tile_rows"] else "auto")
    return LutEngine(system, cells)


def crop(cells, origin):
    """(cells cropped to the live bounding box, its origin (oy, ox), bbox [y0, x0, y1, x1]
    inclusive in plane coordinates; bbox -1s when empty)."""
    occ = cells != 0
    rows, cols = np.flatnonzero(occ.any(1)), np.flatnonzero(occ.any(0))
    if not len(rows):
        return np.zeros((0, 0), np.uint8), tuple(origin), [-1, -1, -1, -1]
    y0, y1, x0, x1 = rows[0], rows[-1], cols[0], cols[-1]
    o = (origin[0] + int(y0), origin[1] + int(x0))
    return cells[y0:y1 + 1, x0:x1 + 1].copy(), o, [o[0], o[1], origin[0] + int(y1), origin[1] + int(x1)]


class Recorder:
    """Samples: population (balls), walls, bounding box; the states when asked."""

    def __init__(self, keep, plane):
        self.keep, self.plane = keep, plane
        self.pop, self.walls, self.bbox, self.states, self.origins = [], [], [], [], []

    def __call__(self, cells, origin):
        self.pop.append(int(np.count_nonzero(cells & 1)))
        self.walls.append(int(np.count_nonzero(cells & 2)))
        sub, o, box = crop(cells, origin)
        self.bbox.append(box)
        if self.keep:
            self.states.append(sub if self.plane else cells.copy())
            self.origins.append(o if self.plane else tuple(origin))

    def fields(self):
        out = dict(population=np.array(self.pop, np.int64), walls=np.array(self.walls, np.int64),
                   bbox=np.array(self.bbox, np.int64))
        if self.keep:
            states = np.empty(len(self.states), object)
            states[:] = self.states
            out.update(states=states, state_origin=np.array(self.origins, np.int64))
        return out


def sample_times(steps, every):
    times = list(range(0, steps + 1, every))
    return times if times[-1] == steps else times + [steps]


def simulate(scene) -> Trajectory:
    t0 = _time.perf_counter()
    system = System(scene)
    tm = scene.time
    cells, info = initial_cells(scene, system)
    if scene.initial["pattern"] == "all_states":
        return _all_states(scene, system, cells, t0)
    initial = cells.copy()
    eng = make_engine(scene, system, cells)
    rec = Recorder(tm["keep_states"], system.plane)
    times = sample_times(tm["steps"], tm["sample_every"])
    setup_s, run_s, last = _time.perf_counter() - t0, 0.0, 0
    for t in times:
        t1 = _time.perf_counter()
        eng.advance(t - last)
        run_s += _time.perf_counter() - t1
        last = t
        rec(*eng.state())
    final, origin = eng.state()
    fields = rec.fields()
    fields.update(cells=final, origin=np.array(origin, np.int64))
    if tm["reverse"]:
        t1 = _time.perf_counter()
        eng.advance(tm["steps"], backward=True)
        run_s += _time.perf_counter() - t1
        back, borigin = eng.state()
        fields.update(initial=initial, reversed=_align(back, borigin, initial.shape))
    return Trajectory(np.array(times, float), fields=fields, meta=dict(
        steps=tm["steps"], dt=1.0, setup_s=setup_s, run_s=run_s, engine_impl=tm["implementation"],
        rule=system.rule_name, neighbourhood=system.neighbourhood, boundary=scene.geometry["boundary"],
        phase0=system.phase0, final_phase=(system.phase0 + tm["steps"]) % 2, circuit=info,
        cell_updates=tm["steps"] * int(np.prod(system.shape)) * (2 if tm["reverse"] else 1),
        terms=[f"{t_.spec.effect}:{t_.spec.model}" for t_ in system.terms]))


def _align(cells, origin, shape):
    """The plane state cut back to the initial window (origin (0, 0)), for the reversal check;
    cells outside the window must be empty, else the window is returned with them counted by
    the caller as differences (the mismatch observable sees the population)."""
    oy, ox = -origin[0], -origin[1]
    return cells[oy:oy + shape[0], ox:ox + shape[1]].copy()


def _all_states(scene, system, batch, t0):
    """One step from every state of a small torus: successors (2^n,) int64 state codes."""
    eng = LutEngine(system, batch)
    t1 = _time.perf_counter()
    eng.advance(1)
    run_s = _time.perf_counter() - t1
    n = batch.shape[1] * batch.shape[2]
    flat = (eng.cells & 1).reshape(len(batch), n).astype(np.int64)
    codes = (flat << np.arange(n)).sum(1)
    return Trajectory(np.array([0.0, 1.0]), fields=dict(successors=codes, cells_per_state=n), meta=dict(
        steps=1, dt=1.0, setup_s=t1 - t0, run_s=run_s, engine_impl="lut", rule=system.rule_name,
        neighbourhood=system.neighbourhood, boundary="torus", circuit={},
        cell_updates=int(len(batch)) * n, terms=[f"{t.spec.effect}:{t.spec.model}" for t in system.terms]))


# --- pre-flight and resources ------------------------------------------------------------------

def preflight(scene) -> list[Limit]:
    """No stability limit (an automaton is exact); every key is checked by System and by the
    initial state's construction, before anything runs."""
    system = System(scene)
    if scene.initial["pattern"] != "all_states":
        initial_cells(scene, system)
    return []


def extent(scene):
    """Upper bound on the lattice (ny, nx): on the plane a pattern spreads at most one cell a
    step on each side (the speed of light), plus the growth chunk."""
    g, steps = scene.geometry, scene.time["steps"] * (2 if scene.time["reverse"] else 1)
    if g["boundary"] == "torus":
        return g["ny"], g["nx"]
    from .engine import GROW
    return g["ny"] + 2 * (steps + GROW), g["nx"] + 2 * (steps + GROW)


def resources(scene) -> Resources:
    """Peak memory from the scene keys: the look-up-table engine holds the uint8 cells, an int16
    index and a few uint8 temporaries (about 12 B a cell); the bit-packed one two buffers of
    1 bit a cell plus two ghost words a row (partival.reference.automata.bitpack) and the 1 B a cell
    unpacked state at a sample; building the initial state, a soup draws a float64 a cell (with
    its comparison and the uint8 cells: 10 B a cell of the initial lattice; measured 9 on 4096^2);
    kept states add one lattice a sample; 'all_states' holds 2^n lattices. The LUT engine
    measured 14 B a cell (2048^2): 16 are counted."""
    g, tm, ini = scene.geometry, scene.time, scene.initial
    ny, nx = extent(scene)
    cells = float(ny) * float(nx)
    if ini["pattern"] == "all_states":
        n = g["nx"] * g["ny"]
        return Resources(12.0 * 2.0 ** min(n, 64) * n, 1, ("geometry.nx", "geometry.ny"),
                         f"every state of a {g['ny']} x {g['nx']} torus", ("time.steps",))
    per = 16.0 if tm["implementation"] == "lut" else 1.0 + 0.25 * (nx + 128) / nx
    init = (10.0 if ini["pattern"] == "soup" else 2.0) * float(g["nx"]) * float(g["ny"])
    check_sampling(scene, tm["steps"], steps_from="time.steps")
    samples = len(range(0, tm["steps"] + 1, tm["sample_every"])) + 1
    kept = samples * cells if tm["keep_states"] else 0.0
    # temporal blocking's tiles: two buffers a thread (bitpack.tiles_nbytes; counted as B3/S23's, the
    # larger, whatever the rule)
    tiles = (float(tiles_nbytes(nx // 64, tm["tile_rows"], tm["tile_generations"], True, max(1, tm["threads"])))
             if tm["tile_rows"] else 0.0)
    keys = ("geometry.nx", "geometry.ny", "time.steps") if g["boundary"] == "plane" else ("geometry.nx", "geometry.ny")
    if tm["keep_states"]:
        keys = keys + ("time.keep_states", "time.sample_every")
    return Resources(max(per * cells, init) + kept + tiles + (2 * cells if tm["reverse"] else 0), float(tm["steps"]), keys,
                     f"a {ny} x {nx} lattice ({tm['implementation']}) and {samples if tm['keep_states'] else 0} "
                     "kept states", ("time.steps",))
