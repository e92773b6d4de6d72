"""Initial states: named Life patterns (RLE), the RLE format, random soups, all states.

RLE (run-length encoded, the format of Golly and LifeWiki): rows top to bottom separated by
`$`, `b` dead, `o` live, a count before a tag repeats it, `!` ends; an `x = .., y = ..` header
and `#` comment lines are optional. A pattern is returned as a (h, w) uint8 array, row 0 at
the top (array row 0).

The named patterns are the standard ones, as given on their LifeWiki pages (cited in
cases/data/PROVENANCE-automata.md with their published periods and populations); the tests
check each against its published period and population.
"""
from __future__ import annotations

import re

import numpy as np


class PatternError(ValueError):
    """An RLE pattern that cannot be read (the scene loader names the key)."""



NAMED = {
    # still lifes
    "block": "2o$2o!",
    "beehive": "b2o$o2bo$b2o!",
    "loaf": "b2o$o2bo$bobo$2bo!",
    "boat": "2o$obo$bo!",
    "tub": "bo$obo$bo!",
    # oscillators
    "blinker": "3o!",
    "toad": "b3o$3o!",
    "beacon": "2o$2o$2b2o$2b2o!",
    "pulsar": ("2b3o3b3o2$o4bobo4bo$o4bobo4bo$o4bobo4bo$2b3o3b3o2$2b3o3b3o$o4bobo4bo$"
               "o4bobo4bo$o4bobo4bo2$2b3o3b3o!"),
    "pentadecathlon": "2bo4bo$2ob4ob2o$2bo4bo!",
    # spaceships
    "glider": "bo$2bo$3o!",
    "lwss": "bo2bo$o$o3bo$4o!",
    # a gun
    "gosper_gun": ("24bo$22bobo$12b2o6b2o12b2o$11bo3bo4b2o12b2o$2o8bo5bo3b2o$2o8bo3bob2o4bobo$"
                   "10bo5bo7bo$11bo3bo$12b2o!"),
    # methuselahs
    "r_pentomino": "b2o$2o$bo!",
    "diehard": "6bo$2o$bo3b3o!",
    "acorn": "bo$3bo$2o2b3o!",
}


_TOKEN = re.compile(r"(\d*)(.)", re.S)


def _runs(text: str):
    """RLE text -> [(count, tag)] up to '!' (tags b o . * $), without expanding any run.
    PatternError naming the offending character when malformed."""
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if lines and re.match(r"^x\s*=", lines[0]):
        lines = lines[1:]
    runs = []
    for m in _TOKEN.finditer("".join(lines)):
        count, ch = m.groups()
        if ch == "!":
            break
        if ch.isdigit():  # only digits are left: \d* gave the last one back to (.)
            raise PatternError("malformed RLE: a count with no tag at the end")
        if ch not in "bo.*$":
            raise PatternError(f"malformed RLE: unexpected {ch!r} at position {m.start(2)} (tags: b o $ !)")
        runs.append((int(count) if count else 1, ch))
    return runs


def rle_extent(text: str) -> tuple[int, int]:
    """(rows, columns) of an RLE pattern from its run counts alone (nothing is decoded)."""
    h, w, x = 1, 0, 0
    for n, ch in _runs(text):
        if ch == "$":
            h, x = h + n, 0
        else:
            x += n
            w = max(w, x)
    if w == 0:
        raise PatternError("malformed RLE: the pattern has no cells")
    return h, w


def parse_rle(text: str, fit: tuple[int, int] | None = None) -> np.ndarray:
    """RLE text -> (h, w) uint8 pattern (1 = live). PatternError naming the offending
    character when malformed, or (fit = (rows, columns)) when the pattern is larger than that:
    checked from the run counts before anything is allocated."""
    h, w = rle_extent(text)
    if fit is not None and (h > fit[0] or w > fit[1]):
        raise PatternError(f"the pattern is {h} rows x {w} columns, larger than the {fit[0]} x {fit[1]} "
                           "lattice (geometry.ny x geometry.nx)")
    out = np.zeros((h, w), np.uint8)
    y = x = 0
    for n, ch in _runs(text):
        if ch == "$":
            y, x = y + n, 0
            continue
        if ch in "o*":
            out[y, x:x + n] = 1
        x += n
    return out


def to_rle(cells: np.ndarray, rule: str = "B3/S23") -> str:
    """(h, w) 0/1 array -> RLE text with an `x = w, y = h, rule = ...` header (for peers)."""
    h, w = cells.shape
    out = []
    for row in np.asarray(cells, bool):
        edges = np.flatnonzero(np.diff(np.r_[0, row.astype(np.int8), 0]))
        runs, last = [], 0
        for a, b in zip(edges[0::2], edges[1::2]):
            if a > last:
                runs.append(f"{a - last if a - last > 1 else ''}b")
            runs.append(f"{b - a if b - a > 1 else ''}o")
            last = b
        out.append("".join(runs))
    body = "$".join(out) + "!"
    wrapped = "\n".join(body[i:i + 70] for i in range(0, len(body), 70))
    return f"x = {w}, y = {h}, rule = {rule}\n{wrapped}\n"


def named(name: str) -> np.ndarray:
    return parse_rle(NAMED[name])


def soup(shape, density: float, rng) -> np.ndarray:
    """(ny, nx) uint8, each cell live with probability `density` (uniform draws in row order, a
    block of rows at a time: the same cells as one draw of the whole shape, without its float64
    temporary, 2 GiB at 16384^2)."""
    out = np.empty(shape, np.uint8)
    rows = out.reshape(shape[0], -1)
    step = max(1, (1 << 22) // max(1, rows.shape[1]))
    for j in range(0, rows.shape[0], step):
        np.less(rng.random((min(step, rows.shape[0] - j), rows.shape[1])), density, out=rows[j:j + step])
    return out


def all_states(ny: int, nx: int) -> np.ndarray:
    """(2 ** (ny nx), ny, nx) uint8: every state of a small lattice, state s has cell
    (j, i) = bit j nx + i of s."""
    n = ny * nx
    s = np.arange(2 ** n, dtype=np.int64)
    return ((s[:, None] >> np.arange(n)) & 1).astype(np.uint8).reshape(-1, ny, nx)
