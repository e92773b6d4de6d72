"""Cellular-automaton rules as look-up tables (chapter 10.3.3: "the bits at each site as an
index into a look-up table").

Two neighbourhoods, one idea: the state bits of a neighbourhood, read in a fixed order, form
an integer that indexes a table.

Moore (Life and every outer-totalistic rule): the 3 x 3 neighbourhood of cell (j, i), read in
raster order, bit k = cell (j + dj, i + di) with k = 3 (dj + 1) + (di + 1) (the centre is
bit 4); the table (512,) uint8 holds the cell's next state.

Margolus (Toffoli & Margolus 1987, ch. 12 and 18; Margolus 1984): the lattice is cut into
2 x 2 blocks whose origin alternates between (0, 0) and (1, 1) on successive steps, and each
block is replaced as a whole. Corners c = 0 UL, 1 UR, 2 LL, 3 LR ("upper" = the lower row
index); a cell holds `planes` bits (plane 0: a particle or ball, plane 1: a wall), and bit
4 q + c of the block index is plane q of corner c. The table (16 ** planes,) maps a block
index to the new block index. A particle at corner c of a block moves to the opposite corner
3 - c, i.e. one cell diagonally; that corner belongs to a block of the other partition,
where it is again at corner c: free flight along a diagonal.
"""
from __future__ import annotations

import re

import numpy as np


class RuleError(ValueError):
    """A rule string or table that is not a valid rule (the scene loader names the key)."""



MOORE = [(dj, di) for dj in (-1, 0, 1) for di in (-1, 0, 1)]  # bit k = MOORE[k]
CENTRE = 4
OPPOSITE = np.array([3, 2, 1, 0])  # corner c -> 3 - c
DIAGONALS = (0b1001, 0b0110)  # {UL, LR} and {UR, LL}


# --- outer-totalistic rules (Life) ------------------------------------------------------------

_BS = re.compile(r"^B([0-8]*)/?S([0-8]*)$")
_SB = re.compile(r"^([0-8]*)/([0-8]*)$")


def parse_rule(text: str) -> tuple[frozenset, frozenset]:
    """'B3/S23' (also 'b3s23', 'B36/S23'; or the older survive/birth form '23/3') ->
    (births, survivals): the neighbour counts 0-8 at which a dead cell is born and a live cell
    survives (Gardner 1970 for Life; the notation of Golly and LifeWiki). ValueError with the
    reason when malformed (the scene loader turns it into a SceneError)."""
    if not isinstance(text, str):
        raise RuleError(f"expected a rule string such as 'B3/S23', got {text!r}")
    t = text.strip().upper()
    m = _BS.match(t)
    if m:
        b, s = m.group(1), m.group(2)
    else:
        m = _SB.match(t)
        if not m:
            raise RuleError(f"malformed rule {text!r}: expected B<digits>/S<digits> with digits 0-8 "
                             "(e.g. 'B3/S23') or <survive>/<birth> (e.g. '23/3')")
        s, b = m.group(1), m.group(2)
    for part, name in ((b, "birth"), (s, "survival")):
        if len(set(part)) != len(part):
            raise RuleError(f"malformed rule {text!r}: a {name} count is repeated")
    return frozenset(int(c) for c in b), frozenset(int(c) for c in s)


def rule_string(births, survivals) -> str:
    """The canonical form 'B3/S23'."""
    return "B" + "".join(map(str, sorted(births))) + "/S" + "".join(map(str, sorted(survivals)))


def moore_table(births, survivals) -> np.ndarray:
    """(512,) uint8: next state of the centre for each 3 x 3 neighbourhood index."""
    idx = np.arange(512)
    alive = (idx >> CENTRE) & 1
    bits = (idx[:, None] >> np.arange(9)) & 1
    n = bits.sum(1) - alive
    born = np.isin(n, sorted(births))
    stay = np.isin(n, sorted(survivals))
    return np.where(alive == 1, stay, born).astype(np.uint8)


# --- Margolus block rules ----------------------------------------------------------------------

def _corners(s):
    return [c for c in range(4) if (s >> c) & 1]


def _rotate180(s):
    return sum(1 << (3 - c) for c in _corners(s))


def bbmca_block(s: int) -> int:
    """Margolus's billiard-ball rule on one block of particle bits s (0-15), Margolus 1984 and
    Toffoli & Margolus 1987 ch. 18 (the same as Golly's BBM-Margolus-emulated): a lone particle
    moves to the opposite corner; two particles on a diagonal leave on the other diagonal (the
    collision); every other block -- two side by side, three, four, none -- is unchanged."""
    c = _corners(s)
    if len(c) == 1:
        return 1 << (3 - c[0])
    if s in DIAGONALS:
        return DIAGONALS[1] if s == DIAGONALS[0] else DIAGONALS[0]
    return s


def bbm_table() -> np.ndarray:
    """(256,) uint8 billiard-ball table with a wall plane (chapter 10.3.3: "one extra bit per
    site ... to represent the walls"): balls in bits 0-3, walls in bits 4-7. A block holding
    any wall cell is unchanged (walls never move); a block without one follows bbmca_block.
    Where every block that touches a wall holds two side-by-side wall cells or more, this is
    exactly Margolus's one-bit rule with the walls drawn as particles (asserted in the tests)."""
    t = np.arange(256, dtype=np.uint8)
    for s in range(16):
        t[s] = bbmca_block(s)
    return t


def hpp_block(s: int) -> int:
    """The HPP gas as a Margolus rule (Toffoli & Margolus 1987, ch. 12; Golly's
    HPPMargolus_emulated): every particle moves to the opposite corner (the block turns by 180
    degrees), except a head-on pair on a diagonal, which leaves on the other diagonal (the HPP
    collision, Hardy, de Pazzis & Pomeau 1976)."""
    if s in DIAGONALS:
        return DIAGONALS[1] if s == DIAGONALS[0] else DIAGONALS[0]
    return _rotate180(s)


def hpp_table() -> np.ndarray:
    """(16,) uint8: hpp_block on every block."""
    return np.array([hpp_block(s) for s in range(16)], np.uint8)


def inverse(table: np.ndarray) -> np.ndarray:
    """The inverse of a bijective block table (the time-reversed rule: apply it with the
    partitions in reverse order). ValueError if the table is not a permutation."""
    if not np.array_equal(np.sort(table), np.arange(len(table))):
        raise RuleError("the table is not a bijection: the rule is not reversible")
    inv = np.empty_like(table)
    inv[table] = np.arange(len(table), dtype=table.dtype)
    return inv
