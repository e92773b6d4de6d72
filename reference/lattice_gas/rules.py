"""Lattice-gas rules as data: lattices, collision look-up tables, walls, forcing, randomness
(chapter 10.3.1, Figs. 10.3-10.4; the look-up-table architecture of 10.3.3).

A site's state is one byte `cells[j, i]` (uint8); bit k set = a particle on link k, moving
with unit speed along c_k (bit 6 of a 7-bit triangular lattice: the rest particle, c = 0).

Square lattice (HPP, Hardy, de Pazzis & Pomeau 1976): c_k = (cos k pi/2, sin k pi/2), site
(j, i) at (i, j). Triangular lattice (FHP, Frisch, Hasslacher & Pomeau 1986): c_k =
(cos k pi/3, sin k pi/3) (Fig. 10.3), site (j, i) at (i + (j mod 2)/2, j sqrt(3)/2): odd rows
are offset by half a link, so the up/down neighbours of a site depend on its row's parity.

Every collision table is T[r, s] -> s' over ALL 2**nbits states s and both values of the
chirality bit r (which of the two head-on outcomes: +60 or -60 degrees). It is built here
from the rules written out in words, and verified exhaustively in tests/test_lattice_gas.py.
Momenta are kept as integers: p = (mx * sx, my * sy) with (sx, sy) = (1, 1) on the square
lattice and (1/2, sqrt(3)/2) on the triangular one, so conservation is checked bitwise.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SQ3_2 = np.sqrt(3.0) / 2.0
M64 = np.uint64(0xFFFFFFFFFFFFFFFF)


@dataclass(frozen=True)
class Lattice:
    """name; nbits; moving: number of moving links; c: (nbits, 2) velocities; mx, my: (nbits,)
    integer momenta; scale: (sx, sy); opposite: (nbits,) link of -c_k (rest -> rest);
    dy: (nbits,) row step; dx: (2, nbits) column step for even / odd source rows;
    row_height: y spacing of rows; site_area: area per site (lattice units)."""

    name: str
    nbits: int
    moving: int
    c: np.ndarray
    mx: np.ndarray
    my: np.ndarray
    scale: tuple
    opposite: np.ndarray
    dy: np.ndarray
    dx: np.ndarray
    row_height: float
    site_area: float

    @property
    def rest(self) -> bool:
        return self.nbits > self.moving

    def alpha(self) -> float:
        """Linear equilibrium f_k = d (1 + alpha c_k.u): alpha = nbits / sum_k c_kx^2."""
        return self.nbits / float((self.c[:, 0] ** 2).sum())


def square() -> Lattice:
    k = np.arange(4)
    c = np.round(np.stack([np.cos(k * np.pi / 2), np.sin(k * np.pi / 2)], 1))
    return Lattice("square", 4, 4, c, c[:, 0].astype(int), c[:, 1].astype(int), (1.0, 1.0),
                   (k + 2) % 4, c[:, 1].astype(int), np.stack([c[:, 0].astype(int)] * 2), 1.0, 1.0)


def triangular(rest: bool = False) -> Lattice:
    k = np.arange(6)
    c = np.stack([np.cos(k * np.pi / 3), np.sin(k * np.pi / 3)], 1)
    mx = np.array([2, 1, -1, -2, -1, 1])
    my = np.array([0, 1, 1, 0, -1, -1])
    # column steps from an even (x = i) and an odd (x = i + 1/2) row, links 0..5
    dx = np.array([[1, 0, -1, -1, -1, 0], [1, 1, 0, -1, 0, 1]])
    opp = (k + 3) % 6
    if rest:
        c, mx, my = np.vstack([c, [0.0, 0.0]]), np.append(mx, 0), np.append(my, 0)
        dx, opp = np.hstack([dx, [[0], [0]]]), np.append(opp, 6)
    dy = my.astype(int).copy()
    return Lattice("triangular", 7 if rest else 6, 6, c, mx, my, (0.5, SQ3_2), opp, dy, dx,
                   SQ3_2, SQ3_2)


# --- collision tables (Fig. 10.4) ------------------------------------------------------------

def _bits(s, n):
    return [(s >> k) & 1 for k in range(n)]


def _state(links):
    return sum(1 << k for k in links)


def hpp_table() -> np.ndarray:
    """HPP: a head-on pair {0, 2} <-> {1, 3} with the other two links empty; everything else
    passes through. Deterministic: the same for both chirality bits. Shape (2, 16)."""
    t = np.arange(16, dtype=np.uint8)
    t[_state([0, 2])], t[_state([1, 3])] = _state([1, 3]), _state([0, 2])
    return np.stack([t, t])


def fhp_table(model: str) -> np.ndarray:
    """FHP collision table T[r, s], shape (2, 64) for 'fhp1' or (2, 128) for 'fhp2'.

    fhp1 (Frisch, Hasslacher & Pomeau 1986; Fig. 10.4):
      - a head-on pair {i, i+3}, other moving links empty -> {i+1, i+4} if r = 1 (rotated by
        +60 degrees) or {i-1, i+2} if r = 0 (-60 degrees);
      - a symmetric triple {0, 2, 4} <-> {1, 3, 5};
      - every other state passes through unchanged.
    fhp2 (d'Humieres & Lallemand 1986; Frisch et al. 1987 Sec. 2; Wolf-Gladrow 2000 Sec. 3.2),
    7 bits with the rest particle on bit 6: the fhp1 collisions with or without a spectator
    rest particle, plus rest + moving i <-> the pair {i-1, i+1} (other links empty).
    """
    n = {"fhp1": 6, "fhp2": 7}[model]
    t = np.tile(np.arange(2 ** n, dtype=np.uint8), (2, 1))
    spectators = [0, 1 << 6] if n == 7 else [0]
    for rest in spectators:
        for i in range(3):
            pair = _state([i, i + 3]) | rest
            t[1, pair] = _state([(i + 1) % 6, (i + 4) % 6]) | rest
            t[0, pair] = _state([(i + 5) % 6, (i + 2) % 6]) | rest
        a, b = _state([0, 2, 4]) | rest, _state([1, 3, 5]) | rest
        t[:, a], t[:, b] = b, a
    if n == 7:
        for i in range(6):
            single, split = _state([i, 6]), _state([(i + 5) % 6, (i + 1) % 6])
            t[:, single], t[:, split] = split, single
    return t


def fhp3_table() -> np.ndarray:
    """FHP-III, the collision-saturated FHP model with a rest particle (Frisch et al. 1987
    Sec. 2; d'Humieres & Lallemand 1986), T[r, s], shape (2, 128): every state whose class
    (mass, momentum) has other members goes to one of them. Classes of 2 swap; classes of 3
    (non-zero momentum) go round the class, forward for r = 1 and backward for r = 0, so that
    averaged over r each other member is reached with probability 1/2. The two zero-momentum
    classes of 5 (mass 3: the triples {0,2,4}, {1,3,5} and the head-on pairs with a rest
    particle {a, a+3, 6}; mass 4: their complements) exchange the triples and rotate the pairs
    by +-60 degrees (r = 1: +60), a choice invariant under the lattice's rotations: a cyclic
    order through all five members gives the same viscosity along x but an anisotropic
    collision operator (tests/test_lattice_gas.py). Each T[r] is a permutation (semi-detailed
    balance), and the rule contains FHP-II's collisions and their particle-hole duals."""
    lat = triangular(True)
    mass, (mx, my) = mass_table(lat), momentum_tables(lat)
    classes: dict[tuple, list[int]] = {}
    for s in range(128):
        classes.setdefault((int(mass[s]), int(mx[s]), int(my[s])), []).append(s)
    t = np.tile(np.arange(128, dtype=np.uint8), (2, 1))
    for members in classes.values():
        n = len(members)
        if n == 5:
            dual = members[0] != _state([0, 2, 4]) and _state([0, 2, 4]) not in members
            flip = (lambda x: 127 ^ x) if dual else (lambda x: x)
            tri = [flip(_state([0, 2, 4])), flip(_state([1, 3, 5]))]
            pairs = [flip(_state([a, a + 3, 6])) for a in range(3)]
            assert sorted(tri + pairs) == members
            t[:, tri[0]], t[:, tri[1]] = tri[1], tri[0]
            for a in range(3):
                t[1, pairs[a]], t[0, pairs[a]] = pairs[(a + 1) % 3], pairs[(a + 2) % 3]
        elif n in (2, 3):
            for i, s in enumerate(members):
                t[1, s], t[0, s] = members[(i + 1) % n], members[(i - 1) % n]
        else:
            assert n == 1, n
    return t


TABLES = {"hpp": hpp_table, "fhp1": lambda: fhp_table("fhp1"), "fhp2": lambda: fhp_table("fhp2"),
          "fhp3": fhp3_table}


def bounce_back_table(lat: Lattice) -> np.ndarray:
    """No-slip wall site: every particle reversed, s -> s with link k moved to opposite[k]."""
    s = np.arange(2 ** lat.nbits)
    out = np.zeros_like(s)
    for k in range(lat.nbits):
        out |= ((s >> k) & 1) << lat.opposite[k]
    return out.astype(np.uint8)


def drive_table(lat: Lattice) -> np.ndarray:
    """Moving-wall (or forcing) move toward +x applied to an outgoing state: on the triangular
    lattice 2 -> 1 and 4 -> 5 (each adds x-momentum 1), on the square lattice 2 -> 0 (adds 2),
    each only where the target link is empty. Used with a Bernoulli bit per site."""
    s = np.arange(2 ** lat.nbits)
    moves = [(2, 1), (4, 5)] if lat.name == "triangular" else [(2, 0)]
    out = s.copy()
    for a, b in moves:
        go = ((out >> a) & 1).astype(bool) & ~((out >> b) & 1).astype(bool)
        out = np.where(go, (out & ~(1 << a)) | (1 << b), out)
    return out.astype(np.uint8)


def force_table(lat: Lattice) -> np.ndarray:
    """Momentum injection in the bulk: a particle on the -x link reversed onto the empty +x link
    (3 -> 0 triangular, 2 -> 0 square): x-momentum +2 per flip (Frisch et al. 1987 Sec. 8)."""
    s = np.arange(2 ** lat.nbits)
    a = 3 if lat.name == "triangular" else 2
    go = ((s >> a) & 1).astype(bool) & ~(s & 1).astype(bool)
    return np.where(go, (s & ~(1 << a)) | 1, s).astype(np.uint8)


def mass_table(lat: Lattice) -> np.ndarray:
    s = np.arange(2 ** lat.nbits)
    return sum((s >> k) & 1 for k in range(lat.nbits)).astype(np.int64)


def momentum_tables(lat: Lattice) -> tuple[np.ndarray, np.ndarray]:
    """Integer momenta (mx, my) of every state: p = (mx * sx, my * sy)."""
    s = np.arange(2 ** lat.nbits)
    mx = sum(((s >> k) & 1) * int(lat.mx[k]) for k in range(lat.nbits))
    my = sum(((s >> k) & 1) * int(lat.my[k]) for k in range(lat.nbits))
    return mx.astype(np.int64), my.astype(np.int64)


def flux_tables(lat: Lattice) -> tuple[np.ndarray, np.ndarray]:
    """Integer x-momentum mx of a state's up-moving (c_y > 0) and down-moving links."""
    s = np.arange(2 ** lat.nbits)
    up = sum(((s >> k) & 1) * int(lat.mx[k]) for k in range(lat.nbits) if lat.my[k] > 0)
    down = sum(((s >> k) & 1) * int(lat.mx[k]) for k in range(lat.nbits) if lat.my[k] < 0)
    return np.asarray(up, np.int64), np.asarray(down, np.int64)


# --- randomness: a counter-based hash, identical in numpy and in the bit-sliced kernels -------

# the random streams of a step: 0 the chirality, then the Bernoulli digits of the forcing (up to
# 16) and of the moving walls (up to 16), in every engine
FORCE_STREAM, WALL_STREAM = 1, 17


def splitmix64(z: np.ndarray) -> np.ndarray:
    """SplitMix64 finaliser (Steele, Lea & Flood 2014) of uint64 counters, elementwise."""
    z = (z + np.uint64(0x9E3779B97F4A7C15)) & M64
    z = ((z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)) & M64
    z = ((z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)) & M64
    return z ^ (z >> np.uint64(31))


def random_words(seed: int, step: int, stream: int, counters: np.ndarray) -> np.ndarray:
    """uint64 random words for one step and one stream (0: chirality, 1..: Bernoulli digits),
    one per word counter (counters: uint64 array of any shape, distinct per word; the lattice
    gas numbers its words by bits.word_counters). Counter-based (SplitMix64 of
    counter x odd constant + key): any engine that visits words in any order draws the same
    bits."""
    key = np.uint64((((seed * 1_000_003 + step) * 64 + stream) * 0x10001) % 2 ** 64)
    idx = np.asarray(counters, dtype=np.uint64)
    return splitmix64((idx * np.uint64(0xD1B54A32D192ED03) + key) & M64)


def probability_digits(p: float, bits: int = 16) -> tuple[int, ...]:
    """Binary digits (most significant first) of p rounded to `bits` bits; exact Bernoulli bits
    come from them by the AND/OR ladder in `bernoulli_words` (p_used = sum d_k 2^-k)."""
    q = int(round(p * 2 ** bits))
    q = min(max(q, 0), 2 ** bits)
    if q == 2 ** bits:
        return (2,)  # probability one
    return tuple((q >> (bits - 1 - k)) & 1 for k in range(bits))


def used_probability(digits) -> float:
    if digits == (2,):
        return 1.0
    return float(sum(d * 2.0 ** -(k + 1) for k, d in enumerate(digits)))


def bernoulli_words(seed, step, stream0, counters, digits) -> np.ndarray:
    """uint64 words (the shape of counters) whose bits are independent Bernoulli(p_used): from
    the least significant digit up, x <- r | x if the digit is 1 else r & x (r: fresh random
    words)."""
    shape = np.shape(counters)
    if digits == (2,):
        return np.full(shape, M64, dtype=np.uint64)
    x = np.zeros(shape, dtype=np.uint64)
    last = max((k for k, d in enumerate(digits) if d), default=-1)
    for k in range(last, -1, -1):
        r = random_words(seed, step, stream0 + k, counters)
        x = (r | x) if digits[k] else (r & x)
    return x


def unpack_bits(words: np.ndarray, nx: int) -> np.ndarray:
    """(ny, nw) uint64 -> (ny, nx) uint8 of bit (i mod 64) of word i // 64."""
    little = np.ascontiguousarray(words, dtype="<u8")  # byte 0 holds bits 0-7
    return np.unpackbits(little.view(np.uint8), axis=-1, bitorder="little")[:, :nx]


# --- Boltzmann (mean-field) viscosity from a table (Frisch et al. 1987 Sec. 6; Henon 1987) ---

def linearized_collision(table: np.ndarray, lat: Lattice, d: float) -> np.ndarray:
    """J (nbits, nbits): dOmega_i/df_k at the uniform state f = d, the chirality averaged.

    Omega_i(f) = sum_s P_f(s) <T(s)_i - s_i>, P_f(s) = prod_k f_k^s_k (1 - f_k)^(1 - s_k);
    dP/df_k = P (s_k - d) / (d (1 - d)) at f = d.
    """
    s = np.arange(2 ** lat.nbits)
    sb = np.stack(_bits(s, lat.nbits), 1).astype(float)  # (S, nbits)
    p = np.prod(np.where(sb > 0, d, 1.0 - d), axis=1)
    out = np.mean([np.stack(_bits(table[r].astype(np.int64), lat.nbits), 1) for r in (0, 1)], axis=0)
    return ((out - sb) * p[:, None]).T @ ((sb - d) / (d * (1 - d)))


def shear_mode(lat: Lattice, frame: str) -> np.ndarray:
    """q_k = c'_x c'_y in the shear's frame: 'axis' (x' = x) or 'diagonal' (x' at 45 degrees)."""
    cx, cy = lat.c[:, 0], lat.c[:, 1]
    return cx * cy if frame == "axis" else 0.5 * (cx ** 2 - cy ** 2)


def shear_eigenvalue(table, lat, d, frame="axis") -> tuple[float, float]:
    """(lambda, residual): J q = -lambda q for the shear mode q; residual |J q + lambda q| / |q|
    (zero when q is an eigenvector, as lattice symmetry requires)."""
    q = shear_mode(lat, frame)
    if not np.any(np.abs(q) > 1e-12):
        return 0.0, 0.0
    jq = linearized_collision(table, lat, d) @ q
    lam = -float(jq @ q / (q @ q))
    return lam, float(np.linalg.norm(jq + lam * q) / np.linalg.norm(q))


def boltzmann_viscosity(table, lat, d, frame="axis") -> float:
    """Kinematic shear viscosity in the Boltzmann approximation, lattice units:
    nu = K (1/lambda - 1/2), K = sum_k q_k^2 / sum_k c_kx^2 (the -1/2 is the propagation
    part; FHP: K = 1/4, HPP diagonal: K = 1/2). Zero when no link carries the shear stress
    (HPP along an axis: q = c_x c_y = 0 on every link, so momentum never crosses a row and
    the shear wave does not decay)."""
    q = shear_mode(lat, frame)
    if not np.any(np.abs(q) > 1e-12):
        return 0.0
    lam, _ = shear_eigenvalue(table, lat, d, frame)
    return float((q @ q) / (lat.c[:, 0] ** 2).sum() * (1.0 / lam - 0.5))
