"""Geometry of the lattice beam of Problem 9.1: sites, springs, supports, loads, stations.

A beam of `rows` atom rows (row spacing s) and `nx` sites per row at spacing a; triangular
(s = a sqrt(3)/2, odd rows shifted by a/2) or square (s = a, optional diagonals). Every site
stands for a Voronoi cell a x s, so the continuum height is H = rows s (the discrete bending
inertia I_d = s^3 Ny (Ny^2 - 1)/12 then differs from H^3/12 by 1/Ny^2). Coordinates are shifted
so that the continuum is [0, L] x [-H/2, H/2] (the FEA domain), L between the support line and
the load line (cantilever) or between the two support lines (three-point).

Supports: "cantilever" - one extra site per row at the left is clamped (x and y fixed); x = 0 is
their mean; the tip load P is shared by the last site of every row (P / rows each, -y), x = L
is their mean. "three_point" - simple supports on two straight sections, so that the ends rotate
freely: u_y = 0 on the first site of every even row (x = 0) and on the last site of every odd
row (their mirror image, x = L), u_x = 0 at the even-row end site nearest the neutral axis; the
centre load P is shared by the site nearest x = L/2 in every row. (Fixing a zigzag end column,
or a few bottom sites, restrains the rotation and stiffens the beam by tens of per cent at
4 rows; a load on a few top sites adds a local indentation that is log-singular in the 2D
continuum.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ..lazyjit import lazy_njit


@dataclass(frozen=True)
class Lattice:
    x: np.ndarray          # (N, 2) rest positions, m
    row: np.ndarray        # (N,) row index
    i: np.ndarray          # (B,) bond ends
    j: np.ndarray
    k: np.ndarray          # (B,) spring stiffness, N/m
    r0: np.ndarray         # (B,) rest length, m
    fixed: np.ndarray      # (F,) fixed dof indices (2 * site + component)
    load: np.ndarray       # (N, 2) external force, N
    L: float               # continuum length, m
    H: float               # continuum height, m
    s: float               # row spacing, m
    a: float               # site spacing, m
    rows: int
    station: float         # x where the deflection is measured (tip or midspan), m
    stations: np.ndarray   # (M,) x of the deflection curve, m
    support: str
    segments: dict         # FEA boundary segments: "load" (x0, x1) on top, "left"/"right" on bottom

    @property
    def n(self) -> int:
        return len(self.x)

    def free_dofs(self) -> np.ndarray:
        return np.setdiff1d(np.arange(2 * self.n), self.fixed)

    def stiffness(self):
        """Linearised stiffness K (2N, 2N), scipy CSR, of the central springs: K_b = k n n^T blocks, N/m."""
        import scipy.sparse as sp
        d = self.x[self.j] - self.x[self.i]
        n = d / np.linalg.norm(d, axis=1, keepdims=True)
        kb = self.k[:, None, None] * n[:, :, None] * n[:, None, :]           # (B, 2, 2)
        I2 = np.arange(2)
        rows, cols, vals = [], [], []
        for p, q, sign in ((self.i, self.i, 1), (self.j, self.j, 1), (self.i, self.j, -1), (self.j, self.i, -1)):
            rows.append((2 * p[:, None, None] + I2[None, :, None]).repeat(2, 2).ravel())
            cols.append((2 * q[:, None, None] + I2[None, None, :]).repeat(2, 1).ravel())
            vals.append(sign * kb.ravel())
        N = 2 * self.n
        return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(N, N))

    def spring_force(self, u) -> np.ndarray:
        """Central linear springs (chapter 10.2.1) along the current bond, from displacements
        u (N, 2): F_i = k e (d/r) with d = d0 + u_j - u_i, e = r - r0 written as
        (2 d0.du + du.du)/(r + r0) so that small elongations keep full precision. Returns (N, 2), N.
        Compiled (_spring_force): damped dynamics calls it once a step, and numpy's per-call
        overhead made it 80 us a step on a 4-row beam."""
        return _spring_force(self.x, self.i, self.j, self.k, self.r0, np.ascontiguousarray(u, dtype=float))

    def curve(self, u, where=None) -> np.ndarray:
        """Deflection w(x) = -mean over rows of u_y interpolated along each row, m.

        u (N, 2) displacements; where (M,) stations (default self.stations)."""
        where = self.stations if where is None else np.atleast_1d(where)
        out = np.zeros(len(where))
        for r in range(self.rows):  # rows are few; each interpolation is vectorised
            sel = self.row == r
            order = np.argsort(self.x[sel, 0])
            out += np.interp(where, self.x[sel, 0][order], u[sel, 1][order])
        return -out / self.rows


def build(geometry, k: float, k_diag: float | None, P: float) -> Lattice:
    """The beam's lattice from the [geometry] table, springs k (and diagonals k_diag), load P."""
    g = geometry
    a, ny, lat, sup = g["spacing"], int(g["rows"]), g["lattice"], g["support"]
    s = a * math.sqrt(3) / 2 if lat == "triangular" else a
    H = ny * s
    nx = max(4, int(round(g["aspect"] * H / a)))
    extra = 1 if sup == "cantilever" else 0
    ii, jj = np.meshgrid(np.arange(nx + extra), np.arange(ny), indexing="xy")
    shift = 0.5 * (jj % 2) if lat == "triangular" else 0.0 * jj
    x = np.column_stack([(a * (ii + shift - extra)).ravel(), (s * jj).ravel()]).astype(float)
    row, col = jj.ravel(), ii.ravel()
    # the continuum runs from the supported sites' line to the loaded (cantilever) / last
    # supported (three-point) sites' line; its height holds the rows' cells
    first, last = np.flatnonzero(col == 0), np.flatnonzero(col == nx + extra - 1)
    if sup == "three_point":  # supports on two straight sections: even rows' first, their mirror's last
        odd = 1 if lat == "triangular" else 0
        first, last = first[row[first] % 2 == 0], last[row[last] % 2 == odd]
    x0 = x[first, 0].mean()
    L = x[last, 0].mean() - x0
    x[:, 0] -= x0
    x[:, 1] -= (ny - 1) * s / 2
    i, j, k_b, r0 = _springs(x, a, lat, k, k_diag)
    load = np.zeros_like(x)
    if sup == "cantilever":
        fixed = np.concatenate([2 * first, 2 * first + 1])
        load[last, 1] = -P / ny
        station = float(x[last, 0].min())
        segments = {"load_x": L}
    else:
        pin = first[np.argmin(np.abs(x[first, 1]))]
        fixed = np.concatenate([2 * first + 1, 2 * last + 1, [2 * pin]])
        mid = np.array([np.flatnonzero(row == r)[np.argmin(np.abs(x[row == r, 0] - L / 2))] for r in range(ny)])
        load[mid, 1] = -P / ny
        station = L / 2
        segments = {"load_x": L / 2, "pin_y": float(x[pin, 1])}
    lo = max(0.0, max(float(x[row == r, 0].min()) for r in range(ny)))
    hi = min(float(x[row == r, 0].max()) for r in range(ny))
    stations = np.linspace(lo, hi, 41)
    return Lattice(x=x, row=row, i=i, j=j, k=k_b, r0=r0, fixed=fixed, load=load, L=L, H=H, s=s, a=a,
                   rows=ny, station=station, stations=stations, support=sup, segments=segments)


def _springs(x, a, lattice, k, k_diag):
    """Nearest-neighbour springs (and square diagonals): i, j, k (B,), r0 (B,)."""
    from ..theory.lattices import bonds

    cut = 1.5 * a if (lattice == "square" and k_diag is not None) else 1.1 * a
    i, j, dx = bonds(x, cut)
    r0 = np.linalg.norm(dx, axis=1)
    kb = np.where(r0 > 1.2 * a, k_diag if k_diag is not None else 0.0, k)
    return i, j, kb, r0


def discrete_inertia(rows: int, s: float) -> float:
    """Bending inertia of `rows` atom rows at spacing s per unit thickness, m^3:
    I_d = s^3 Ny (Ny^2 - 1)/12 (docs/sources.md; H^3/12 (1 - 1/Ny^2) with H = Ny s)."""
    return s**3 * rows * (rows**2 - 1) / 12


@lazy_njit(cache=True)
def _spring_force(x, i, j, k, r0, u):
    """Lattice.spring_force's sums, bond by bond: the forces on the i ends and on the j ends are
    summed apart, in bond order, then subtracted (as np.bincount(i, f) - np.bincount(j, f))."""
    n = u.shape[0]
    on_i, on_j = np.zeros((n, 2)), np.zeros((n, 2))
    for b in range(i.size):
        p, q = i[b], j[b]
        d0x, d0y = x[q, 0] - x[p, 0], x[q, 1] - x[p, 1]
        dux, duy = u[q, 0] - u[p, 0], u[q, 1] - u[p, 1]
        dx, dy = d0x + dux, d0y + duy
        r = np.sqrt(dx * dx + dy * dy)
        e = (2 * (d0x * dux + d0y * duy) + (dux * dux + duy * duy)) / (r + r0[b])
        s = k[b] * e / r
        on_i[p, 0] += s * dx
        on_i[p, 1] += s * dy
        on_j[q, 0] += s * dx
        on_j[q, 1] += s * dy
    return on_i - on_j

