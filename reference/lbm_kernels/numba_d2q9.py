"""Fused collide-stream D2Q9 kernel (numba): the fast path of reference.lbm.

One pass per step reads the 9 populations of a node, collides them (TRT with Guo forcing;
BGK when w+ = w-), and pushes each post-collision population to its neighbour, eq. (10.37),
or, across a wall, back into the node reversed (half-way bounce-back with the moving-wall
term). Arithmetic is the specification's (reference.lbm.collide / stream) term by term, so
the two agree to round-off (tests/test_lbm_fast.py). Layout f[a, x, y], y contiguous; the
outer x loop is parallel (numba prange; numba.set_num_threads sets the thread count).
A double-precision update moves 9 * 8 bytes in and 9 * 8 out: 144 B per cell.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from ..lbm import C, OPP, W

CX = np.ascontiguousarray(C[:, 0]).astype(np.int64)
CY = np.ascontiguousarray(C[:, 1]).astype(np.int64)
WT = W.copy()
OP = OPP.astype(np.int64)


def _collide_stream(f, g, wp, wm, Fx, Fy, walls_y, walls_x, u_top, u_bottom):
    """g <- stream(collide(f)); f, g (9, nx, ny) float64. Returns nothing."""
    nx, ny = f.shape[1], f.shape[2]
    for x in nb.prange(nx):
        fl = np.empty(9)
        fs = np.empty(9)
        neq = np.empty(9)
        src = np.empty(9)
        for y in range(ny):
            rho = 0.0
            jx = 0.0
            jy = 0.0
            for a in range(9):
                v = f[a, x, y]
                fl[a] = v
                rho += v
                jx += CX[a] * v
                jy += CY[a] * v
            ux = (jx + 0.5 * Fx) / rho
            uy = (jy + 0.5 * Fy) / rho
            usq = ux * ux + uy * uy
            uf = ux * Fx + uy * Fy
            # non-equilibrium part and Guo source, then even/odd split
            for a in range(9):
                cu = CX[a] * ux + CY[a] * uy
                feq = WT[a] * rho * (1 + 3 * cu + 4.5 * cu * cu - 1.5 * usq)
                neq[a] = fl[a] - feq
                cf = CX[a] * Fx + CY[a] * Fy
                src[a] = WT[a] * (3 * (cf - uf) + 9 * cu * cf)
            for a in range(9):
                b = OP[a]
                even = 0.5 * (neq[a] + neq[b])
                odd = 0.5 * (neq[a] - neq[b])
                se = 0.5 * (src[a] + src[b])
                so = 0.5 * (src[a] - src[b])
                fs[a] = fl[a] - wp * even - wm * odd + (1 - wp / 2) * se + (1 - wm / 2) * so
            for a in range(9):
                xd = x + CX[a]
                yd = y + CY[a]
                if walls_y and (yd < 0 or yd >= ny):
                    uw = u_bottom if yd < 0 else u_top
                    g[OP[a], x, y] = fs[a] + 6 * WT[OP[a]] * rho * CX[OP[a]] * uw
                elif walls_x and (xd < 0 or xd >= nx):
                    g[OP[a], x, y] = fs[a]
                else:
                    g[a, xd % nx, yd % ny] = fs[a]


def _run(kernel):
    """A jitted loop of n kernel steps with buffer swaps (no per-step Python dispatch)."""
    def run(f, g, n, wp, wm, Fx, Fy, walls_y, walls_x, u_top, u_bottom):
        for _ in range(n):
            kernel(f, g, wp, wm, Fx, Fy, walls_y, walls_x, u_top, u_bottom)
            f, g = g, f
        return f
    return nb.njit(cache=True)(run)


collide_stream = nb.njit(parallel=True, cache=True)(_collide_stream)
collide_stream_serial = nb.njit(cache=True)(_collide_stream)
run_parallel = _run(collide_stream)
run_serial = _run(collide_stream_serial)
PARALLEL_CELLS = 128 * 128  # below this a parallel region costs more than it saves


@nb.njit(parallel=True, fastmath=True, cache=True, boundscheck=False)
def periodic_bgk(f, g, omega):
    """Periodic D2Q9 BGK without force, written for speed (the benchmark's kernel): pull the
    populations from x - c_a, collide, store; g <- collide(stream(f)) in pull form, which equals
    stream(collide(.)) shifted by half a step."""
    nx, ny = f.shape[1], f.shape[2]
    for x in nb.prange(nx):
        xm = (x - 1) % nx
        xp = (x + 1) % nx
        for y in range(ny):
            ym = y - 1 if y > 0 else ny - 1
            yp = y + 1 if y < ny - 1 else 0
            f0 = f[0, x, y]
            f1 = f[1, xm, y]
            f2 = f[2, x, ym]
            f3 = f[3, xp, y]
            f4 = f[4, x, yp]
            f5 = f[5, xm, ym]
            f6 = f[6, xp, ym]
            f7 = f[7, xp, yp]
            f8 = f[8, xm, yp]
            rho = f0 + f1 + f2 + f3 + f4 + f5 + f6 + f7 + f8
            ir = 1.0 / rho
            ux = (f1 - f3 + f5 - f6 - f7 + f8) * ir
            uy = (f2 - f4 + f5 + f6 - f7 - f8) * ir
            u2 = 1.5 * (ux * ux + uy * uy)
            w0 = omega * rho
            a = w0 * (4.0 / 9.0)
            b = w0 * (1.0 / 9.0)
            d = w0 * (1.0 / 36.0)
            k = 1.0 - omega
            g[0, x, y] = k * f0 + a * (1 - u2)
            g[1, x, y] = k * f1 + b * (1 + 3 * ux + 4.5 * ux * ux - u2)
            g[2, x, y] = k * f2 + b * (1 + 3 * uy + 4.5 * uy * uy - u2)
            g[3, x, y] = k * f3 + b * (1 - 3 * ux + 4.5 * ux * ux - u2)
            g[4, x, y] = k * f4 + b * (1 - 3 * uy + 4.5 * uy * uy - u2)
            s = ux + uy
            t = uy - ux
            g[5, x, y] = k * f5 + d * (1 + 3 * s + 4.5 * s * s - u2)
            g[6, x, y] = k * f6 + d * (1 + 3 * t + 4.5 * t * t - u2)
            g[7, x, y] = k * f7 + d * (1 - 3 * s + 4.5 * s * s - u2)
            g[8, x, y] = k * f8 + d * (1 - 3 * t + 4.5 * t * t - u2)


def stepper(lat):
    """advance(f, n) -> f after n fused steps, for the lattice's terms (reference.lbm.Lattice)."""
    args = (float(lat.omega_plus), float(lat.omega_minus), float(lat.force[0]), float(lat.force[1]),
            bool(lat.walls), bool(lat.walls_x), float(lat.u_top), float(lat.u_bottom))

    run = run_parallel if lat.nx * lat.ny >= PARALLEL_CELLS else run_serial

    def advance(f, n):
        f = np.array(f, order="C", copy=True)
        return run(f, np.empty_like(f), n, *args)

    return advance
