"""Lattice-gas automata, HPP and FHP (chapter 10.3.1, eqs. 10.20-10.36; 10.3.3).

Each site holds a few bits (partival.reference.lattice_gas.rules): a particle per link. One step is
collision then transport (eq. 10.20, f_a(X + a, T + 1) = f_a(X, T) after collisions):

  collide   look-up table T[r, s] indexed by the site's bits and a chirality bit r, random
            (a counter-based hash of seed, step and site) or alternating with (i + j + T) mod 2
            -- "switching between the two outgoing choices on alternate site updates" (10.3.1);
  boundary  bounce-back on solid wall rows (no slip); a moving wall adds a drive toward +x
            with a Bernoulli probability per site;
  force     momentum injection: a particle on the -x link reversed onto the empty +x link
            with a small probability (Poiseuille driving);
  stream    every particle moves one link along c_k; triangular odd rows are offset by 1/2.

Two engines give identical states (asserted): 'lut', the readable numpy look-up-table
version (the specification), and 'bitsliced', 64 sites per uint64 word in numba
(partival.reference.lattice_gas.bits; HPP, FHP-I and FHP-II; FHP-III, the collision-saturated table,
on 'lut' only). Mass and momentum are conserved exactly.

Units: lattice units (link length 1, one step = one time unit); rows y_j = j * row_height.
Sampled fields (E ensembles, S samples): snapshot row sums of mass and of the integer momenta
mx, my (p = (mx sx, my sy), rules) and the complex Fourier amplitudes of the
initial wave; and, accumulated over EVERY step since the previous sample (time averages at
no sampling cost), acc_counts (E, S, 2, nbits, ny): the particles on each link per row before
(0) and after (1) the collision, from which the observables build density, velocity, the
collision phase's force (forcing, walls) and the momentum flux across rows.
"""
from __future__ import annotations

import time as _time

import numpy as np

from .. import effects as fx
from . import rules as R
from . import terms as _terms  # noqa: F401  (registers the effect models)
from .bits import nblocks, word_counters
from ..preflight import Limit, Resources
from ..schema import Field, SceneError
from ..integrators import check_sampling, sample_steps, time_fields
from ..trajectory import Trajectory

METHOD = fx.method(
    "lattice_gas", "Lattice gas automata: HPP and FHP", chapter="10.3.1, 10.3.3",
    stages=("collide", "boundary", "force"),
    sections={
        "geometry": {
            "lattice": Field("str", doc="square (HPP, 4 bits) or triangular (FHP, 6 or 7 bits)",
                             choices=("square", "triangular")),
            "rest_particles": Field("bool", False, "a seventh, rest-particle bit (FHP-II)"),
            "nx": Field("int", doc="sites per row (a multiple of 64)", low=0),
            "ny": Field("int", doc="rows (even on the triangular lattice)", low=1),
        },
        "initial": {
            "d": Field("float", doc="mean occupation per link d = rho / nbits", low=0.0, high=1.0,
                       high_inclusive=False),
            "flow": Field("str", "rest", "initial flow", ("rest", "shear_wave", "sound_wave")),
            "amplitude": Field("float", 0.0, "shear-wave velocity or relative density amplitude"),
            "modes": Field("int", 1, "wavelengths across the box", low=0),
            "direction": Field("str", "y", "wave vector along x, y or the diagonal (square)",
                               ("x", "y", "diagonal")),
            "seed": Field("int", 0, "random seed (initial state and dynamics)", low=0,
                          low_inclusive=True),
        },
        "time": {
            "steps": Field("float", doc="time steps (a whole number; a float so that work-precision "
                           "studies can sweep it)", low=0.0),
            **time_fields("sample_every", sample_every=10),
            "warmup": Field("int", 0, "steps before steady-state averaging starts", low=0,
                            low_inclusive=True),
            "ensemble": Field("int", 1, "independent realisations (seeds)", low=0),
            "implementation": Field("str", "lut", "engine: the numpy look-up table (the "
                                    "specification), the same table compiled, or bit-sliced",
                                    ("lut", "lut_compiled", "bitsliced")),
            "threads": Field("int", 1, "numba threads for 'bitsliced'", low=0),
        },
    },
)


# --- the system ---------------------------------------------------------------------------------

class System:
    """Lattice, shape, the built terms and their tables; `rules` for both engines."""

    def __init__(self, scene):
        g, path = scene.geometry, scene.path
        if scene.time["steps"] != int(scene.time["steps"]):
            raise SceneError(path, "time.steps", f"must be a whole number, got {scene.time['steps']}")
        if g["nx"] % 64:
            raise SceneError(path, "geometry.nx", f"must be a multiple of 64 (bit-sliced words), got {g['nx']}")
        if g["lattice"] == "triangular" and g["ny"] % 2:
            raise SceneError(path, "geometry.ny", "must be even on the triangular lattice (periodic rows)")
        if g["lattice"] == "square" and g["rest_particles"]:
            raise SceneError(path, "geometry.rest_particles", "HPP has no rest particle")
        self.lat = R.square() if g["lattice"] == "square" else R.triangular(g["rest_particles"])
        self.shape = (g["ny"], g["nx"])
        self.terms = fx.build_terms(scene, {"shape": self.shape, "lattice": self.lat})
        by = {t.spec.effect: t for t in self.terms}
        coll = by.get("collision")
        if coll is not None:
            need = {"hpp": ("square", 4), "fhp1": ("triangular", 6), "fhp2": ("triangular", 7),
                    "fhp3": ("triangular", 7)}[coll.spec.model]
            if (self.lat.name, self.lat.nbits) != need:
                raise SceneError(path, "effects.collision.model",
                                 f"{coll.spec.model!r} needs the {need[0]} lattice with {need[1]} bits, "
                                 f"the scene has {self.lat.name} with {self.lat.nbits}")
        n = 2 ** self.lat.nbits
        self.table = coll.table if coll else np.tile(np.arange(n, dtype=np.uint8), (2, 1))
        self.code = coll.code if coll else 0
        self.chirality = coll.chirality if coll else "random"
        if self.code == 4 and scene.time["implementation"] == "bitsliced":
            raise SceneError(path, "time.implementation", "the bit-sliced engine implements hpp, fhp1 "
                             "and fhp2; fhp3 runs on a look-up table (valid: 'lut', 'lut_compiled')")
        walls = by.get("walls")
        self.solid = walls.solid if walls else np.zeros(self.shape, bool)
        self.moving = walls.moving if walls else np.zeros(self.shape, bool)
        self.wall_digits = walls.wall_digits if walls else ()
        self.force_digits = by["forcing"].force_digits if "forcing" in by else ()
        # the digits as the compiled engines take them (never empty: their count says how many)
        self.fdig = np.array(self.force_digits or (0,), np.int64)
        self.wdig = np.array(self.wall_digits or (0,), np.int64)
        self.bounce = R.bounce_back_table(self.lat)
        self.drive = R.drive_table(self.lat)
        self.force = R.force_table(self.lat)
        self.mass = R.mass_table(self.lat)
        self.mx, self.my = R.momentum_tables(self.lat)
        self.mx_up, self.mx_down = R.flux_tables(self.lat)
        # counters of the random streams: the word's place in the bit-sliced storage
        self.counters = word_counters(g["ny"], g["nx"] // 64, nblocks(self.lat))

    def positions(self):
        """Site positions x, y (ny, nx), lattice units."""
        ny, nx = self.shape
        j, i = np.mgrid[0:ny, 0:nx].astype(float)
        if self.lat.name == "triangular":
            return i + 0.5 * (j % 2), j * self.lat.row_height
        return i, j


# --- the look-up-table engine (the specification) ---------------------------------------------

def chirality_bits(system, seed, t):
    """(ny, nx) uint8 chirality r of step t."""
    ny, nx = system.shape
    if system.chirality == "alternating":
        j, i = np.mgrid[0:ny, 0:nx]
        return ((i + j + t) % 2).astype(np.uint8)
    return R.unpack_bits(R.random_words(seed, t, 0, system.counters), nx)


def collide(system, cells, seed, t):
    """The collision phase of step t on pre-collision states cells (ny, nx) uint8."""
    ny, nx = system.shape
    # T[r, s] as one flat look-up (r 2^nbits + s): one gather instead of a 2-d fancy index
    index = (chirality_bits(system, seed, t).astype(np.intp) << system.lat.nbits) | cells
    out = np.take(system.table.reshape(-1), index)
    if system.solid.any():
        out = np.where(system.solid, system.bounce[cells], out)
    if system.force_digits:
        b = R.unpack_bits(R.bernoulli_words(seed, t, R.FORCE_STREAM, system.counters, system.force_digits), nx).astype(bool)
        out = np.where(b & ~system.solid, system.force[out], out)
    if system.wall_digits:
        b = R.unpack_bits(R.bernoulli_words(seed, t, R.WALL_STREAM, system.counters, system.wall_digits), nx).astype(bool)
        out = np.where(b & system.moving, system.drive[out], out)
    return out


def stream(system, cells):
    """Transport (eq. 10.20): link k of every site moves to the neighbour along c_k."""
    lat, out = system.lat, np.zeros_like(cells)
    for k in range(lat.nbits):
        plane = (cells >> k) & 1
        moved = np.empty_like(plane)
        moved[0::2] = np.roll(plane[0::2], lat.dx[0, k], axis=1)
        moved[1::2] = np.roll(plane[1::2], lat.dx[1, k], axis=1)
        out |= np.roll(moved, lat.dy[k], axis=0) << k
    return out


def plane_counts(system, cells) -> np.ndarray:
    """(nbits, ny) number of particles on each link, per row."""
    return np.stack([((cells >> k) & 1).sum(1) for k in range(system.lat.nbits)]).astype(np.int64)


class LutEngine:
    """advance(t0, n, counts): n steps; counts (2, nbits, ny) += per-row link occupations
    before (0) and after (1) each collision, when given."""

    def __init__(self, system, cells, seed):
        self.s, self.cells, self.seed = system, cells, seed

    def advance(self, t0, n, counts=None):
        for t in range(t0, t0 + n):
            post = collide(self.s, self.cells, self.seed, t)
            if counts is not None:
                counts[0] += plane_counts(self.s, self.cells)
                counts[1] += plane_counts(self.s, post)
            self.cells = stream(self.s, post)

    def state(self):
        return self.cells


class CompiledLutEngine(LutEngine):
    """The look-up-table engine compiled (partival.reference.lattice_gas.lutkernel): the same states."""

    def advance(self, t0, n, counts=None):
        from . import lutkernel as K
        s, lat = self.s, self.s.lat
        acc = counts is not None
        c = counts if acc else np.zeros((2, lat.nbits, s.shape[0]), np.int64)
        self.cells = K.advance(
            self.cells, t0, n, self.seed, s.table.reshape(-1), lat.nbits, s.chirality != "alternating",
            s.counters, s.solid, s.moving, s.bounce, s.force, s.drive, s.fdig, len(s.force_digits), s.wdig,
            len(s.wall_digits), np.asarray(lat.dx, np.int64), np.asarray(lat.dy, np.int64), acc, c)


class BitEngine:
    """Bit-sliced engine: keeps post-collision planes internally, in the stored layout of
    bits; state() is pre-collision, (ny, nx) uint8."""

    # temporal blocking (kernels._passes) beyond this lattice size (both buffers): below it the
    # lattice sits in the caches, where a plain sweep is as fast and has no halo to recompute
    BLOCK_ABOVE = 64 * 2 ** 20
    BLOCKING = (64, 8)  # (band of block-rows a tile, sweeps a pass): 4 MiB of tile a thread (FHP-I, 16384 columns)

    def __init__(self, system, cells, seed, threads=1, planes=None, blocking="auto"):
        """cells (ny, nx) uint8, or planes (nbits, ny, nx // 64) uint64 instead (cells None);
        blocking: (band, depth) of temporal blocking, None for plain sweeps, or "auto" (BLOCKING
        beyond BLOCK_ABOVE bytes); the states are the same either way."""
        from . import bits as B

        self.B, self.s, self.seed = B, system, seed
        self.K = B.kernels()
        self.K["nb"].set_num_threads(min(threads, self.K["nb"].config.NUMBA_NUM_THREADS))
        lat, ny = system.lat, system.shape[0]
        name = "tri" if lat.name == "triangular" else "sq"
        self.sweep = self.K[name + ("_par" if threads > 1 else "")]
        self.nblk = B.nblocks(lat)
        self.a = B.to_storage(B.pack(cells, lat.nbits) if planes is None else planes, self.nblk)
        self.b = self.a.copy()
        self.solid, self.moving = B.pack_mask(system.solid), B.pack_mask(system.moving)
        self.offs, self.dxs = B.pull_layout(lat, ny)
        # rows the flat vectorised loop may take: no solid site, and no moving one if it drives
        special = system.solid.any(1) | (bool(system.wall_digits) & system.moving.any(1))  # no (ny, nx) temporaries
        self.work = B.work_list(special, self.nblk, self.a.shape[2] - 2)
        self.chir = 0 if system.chirality == "random" else 1
        if blocking == "auto":
            blocking = self.BLOCKING if 2 * self.a.nbytes > self.BLOCK_ABOVE else None
        self.blocking, self.threads = blocking, threads
        if blocking:
            band, depth = blocking
            self.tile_offs, self.tile_dxs = B.pull_layout(lat, self.nblk * (band + 2 * depth))
            self.special = special.astype(np.int64)

    def advance(self, t0, n, counts=None):
        if n <= 0:
            return
        acc = counts is not None
        c = counts if acc else np.zeros((2, self.s.lat.nbits, self.s.shape[0]), np.int64)
        if self.blocking:
            band, depth = self.blocking
            par = self.threads > 1
            self.a, self.b = self.K["blocked_par" if par else "blocked"](
                self.a, self.b, t0, n, self.seed, self.nblk == 2, self.s.code, self.chir, self.solid,
                self.moving, self.s.fdig, len(self.s.force_digits), self.s.wdig, len(self.s.wall_digits),
                self.tile_dxs, self.tile_offs, self.s.lat.rest, acc, c, self.special, band, depth,
                self.threads if par else 1)
            return
        self.a, self.b = self.sweep(
            self.a, self.b, t0, n, self.seed, self.s.code, self.chir, self.solid, self.moving,
            self.s.fdig, len(self.s.force_digits), self.s.wdig, len(self.s.wall_digits), self.dxs, self.offs,
            self.s.lat.rest, acc, c, self.work)

    def state(self):
        return self.B.unpack(self.B.from_storage(self.a, self.nblk))


# --- initial state -------------------------------------------------------------------------------

def wavevector(scene, system):
    """(kx, ky) of the initial wave, 1/lattice unit, and the unit vector of the shear velocity."""
    ini, g, lat = scene.initial, scene.geometry, system.lat
    ly = g["ny"] * lat.row_height
    m = 2 * np.pi * ini["modes"]
    if ini["direction"] == "x":
        return np.array([m / g["nx"], 0.0]), np.array([0.0, 1.0])
    if ini["direction"] == "y":
        return np.array([0.0, m / ly]), np.array([1.0, 0.0])
    if lat.name != "square" or g["nx"] != g["ny"]:
        raise SceneError(scene.path, "initial.direction", "'diagonal' needs the square lattice with nx = ny")
    return np.array([m / g["nx"], m / g["ny"]]), np.array([1.0, -1.0]) / np.sqrt(2)


def initial_cells(scene, system, rng):
    """Each link occupied with probability f_k = d (1 + alpha c_k.u) (shear wave, u = A sin(k.x)
    e_u) or d (1 + A cos(k.x)) (sound wave); alpha = nbits / sum c_kx^2 gives rho u exactly."""
    ini, lat = scene.initial, system.lat
    x, y = system.positions()
    kv, eu = wavevector(scene, system)
    phase = kv[0] * x + kv[1] * y
    f = np.full(system.shape + (lat.nbits,), ini["d"])
    if ini["flow"] == "shear_wave":
        cu = (lat.c @ eu)[None, None, :] * (ini["amplitude"] * np.sin(phase))[..., None]
        f = f * (1 + lat.alpha() * cu)
    elif ini["flow"] == "sound_wave":
        f = f * (1 + ini["amplitude"] * np.cos(phase))[..., None]
    occ = rng.random(f.shape) < f
    cells = (occ * (1 << np.arange(lat.nbits))).sum(-1).astype(np.uint8)
    return np.where(system.solid, 0, cells).astype(np.uint8)


# --- sampling ------------------------------------------------------------------------------------

def sample(system, cells, phase_exp, eu):
    """Snapshot row sums (ny,) of mass, mx, my; complex amplitudes of the initial wave in the
    momentum along e_u and in the mass."""
    mass, mx, my = system.mass[cells], system.mx[cells], system.my[cells]
    sx, sy = system.lat.scale
    ju = (mx * sx) * eu[0] + (my * sy) * eu[1]
    return mass.sum(1), mx.sum(1), my.sum(1), (ju * phase_exp).sum(), (mass * phase_exp).sum()


def simulate(scene) -> Trajectory:
    t0 = _time.perf_counter()
    system = System(scene)
    tm, ini = scene.time, scene.initial
    x, y = system.positions()
    kv, eu = wavevector(scene, system)
    phase_exp = np.exp(-1j * (kv[0] * x + kv[1] * y))
    steps = int(tm["steps"])
    times = sample_steps(steps, tm["sample_every"]).tolist()
    keys = ("row_mass", "row_mx", "row_my", "mode_j", "mode_rho")
    out = {k: [] for k in keys}
    finals, run_s, setup_s = [], 0.0, _time.perf_counter() - t0
    for e in range(tm["ensemble"]):
        seed = ini["seed"] * 4099 + e
        cells = initial_cells(scene, system, np.random.default_rng([ini["seed"], e]))
        t1 = _time.perf_counter()
        eng = (BitEngine(system, cells, seed, tm["threads"]) if tm["implementation"] == "bitsliced"
               else CompiledLutEngine(system, cells, seed) if tm["implementation"] == "lut_compiled"
               else LutEngine(system, cells, seed))
        setup_s += _time.perf_counter() - t1
        rows = {k: [] for k in keys}
        last, acc = 0, []
        for t in times:
            counts = np.zeros((2, system.lat.nbits, system.shape[0]), np.int64)
            t1 = _time.perf_counter()
            eng.advance(last, t - last, counts)
            run_s += _time.perf_counter() - t1
            last = t
            acc.append(counts)
            for k, v in zip(keys, sample(system, eng.state(), phase_exp, eu)):
                rows[k].append(v)
        finals.append(eng.state())
        for k in keys:
            out[k].append(np.array(rows[k]))
        out.setdefault("acc_counts", []).append(np.array(acc))
    fields = {k: np.array(v) for k, v in out.items()}
    fields["acc_steps"] = np.diff(np.array([0] + times))
    fields["cells"] = np.array(finals)
    fields["solid"] = system.solid
    return Trajectory(np.array(times, float), fields=fields, meta=dict(
        steps=steps, dt=1.0, setup_s=setup_s, run_s=run_s, engine_impl=tm["implementation"],
        site_updates=steps * tm["ensemble"] * system.shape[0] * system.shape[1],
        force_probability=R.used_probability(system.force_digits) if system.force_digits else 0.0,
        wall_probability=R.used_probability(system.wall_digits) if system.wall_digits else 0.0,
        terms=[f"{t_.spec.effect}:{t_.spec.model}" for t_ in system.terms],
        # the links in the bit order of the counts, for the judges' coarse-graining
        lattice=dict(name=system.lat.name, mx=system.lat.mx, my=system.lat.my, scale=system.lat.scale,
                     row_height=system.lat.row_height, site_area=system.lat.site_area)))


# --- pre-flight ------------------------------------------------------------------------------------

def resources(scene) -> Resources:
    """The initial occupation probabilities and random numbers (2 x nbits float64 a site), the
    site states, the positions and the temporaries (20 nbits + 60 B a site: measured 175 B with
    6 bits); per sample the row sums and link counts (3 + 2 nbits int64 a
    row), for every ensemble member."""
    g, tm = scene.geometry, scene.time
    nbits = 4 if g["lattice"] == "square" else 6 + g["rest_particles"]
    sites = float(g["nx"]) * g["ny"]
    check_sampling(scene, tm["steps"], steps_from="time.steps")
    if tm["warmup"] and tm["warmup"] >= tm["steps"]:  # every average starts after it: none would
        raise SceneError(scene.path, "time.warmup", f"time.warmup = {tm['warmup']} is not below time.steps = "
                         f"{tm['steps']:g}: no step is left to average over")
    samples = tm["steps"] // tm["sample_every"] + 2
    per_sample = 8.0 * (3 + 2 * nbits) * g["ny"] * tm["ensemble"]
    lattice, kept = sites * (20 * nbits + 60), samples * per_sample
    # blame the factor further from an ordinary run (about 100 members, 100 samples, 1e4 steps)
    many = tm["ensemble"] >= samples
    kept_keys = ("time.ensemble", "time.steps", "time.sample_every") if many else (
        "time.steps", "time.sample_every", "time.ensemble")
    keys = ("geometry.nx", "geometry.ny") + kept_keys if lattice >= kept else kept_keys + ("geometry.nx", "geometry.ny")
    step_keys = ("time.ensemble", "time.steps") if tm["ensemble"] / 100 > tm["steps"] / 1e4 else ("time.steps", "time.ensemble")
    return Resources(lattice + kept, tm["steps"] * tm["ensemble"], keys,
                     f"{sites:.3g} sites, {samples:.3g} samples, {tm['ensemble']} ensemble members", step_keys=step_keys)


def preflight(scene) -> list[Limit]:
    """Occupations must stay in [0, 1]; low Mach number (u <~ 0.3 c, Frisch et al. 1987 Sec. 6)
    for the initial wave and for the predicted Poiseuille centre-line velocity."""
    system = System(scene)
    lat, ini, limits = system.lat, scene.initial, []
    a = abs(ini["amplitude"])
    if ini["flow"] == "shear_wave":
        cmax = float(np.abs(lat.c @ wavevector(scene, system)[1]).max())
        limits.append(Limit("initial.amplitude", a, (1 / ini["d"] - 1) / (lat.alpha() * cmax),
                            "occupation d (1 + alpha c.u) must stay <= 1"))
        if a > 0.3:
            limits.append(Limit("initial.amplitude", a, 0.3, f"shear-wave amplitude {a:g} > 0.3: "
                                "beyond low-Mach hydrodynamics", refuse=False))
    if ini["flow"] == "sound_wave":
        limits.append(Limit("initial.amplitude", a, min(1 / ini["d"] - 1, 1.0),
                            "occupation d (1 + A cos) must stay in [0, 1]"))
    if system.force_digits and system.code in (2, 3, 4):
        p, d = R.used_probability(system.force_digits), ini["d"]
        nu = R.boltzmann_viscosity(system.table, lat, d)
        h = (scene.geometry["ny"] - 2) * lat.row_height
        accel = 2 * p * (1 - d) / lat.nbits  # 2 p d (1 - d) per site over rho = nbits d
        u_c = accel * h * h / (8 * nu)
        if u_c > 0.3:
            limits.append(Limit("effects.forcing.probability", p, 0.3 * p / u_c,
                                f"predicted centre-line velocity {u_c:.3g} (F H^2 / (8 nu), Boltzmann "
                                f"nu = {nu:.4g}) > 0.3: beyond low-Mach hydrodynamics", refuse=False))
    return limits
