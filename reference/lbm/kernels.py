"""Fused collide-stream D2Q9 kernel (numba): the fast path of partival.reference.lbm.

One pass per step reads the 9 populations of a node, collides them (TRT with Guo forcing;
BGK when w+ = w-), and pushes each post-collision population to its neighbour, eq. (10.37),
or, across a wall, back into the node reversed (half-way bounce-back with the moving-wall
term). Arithmetic is the specification's (partival.reference.lbm.collide / stream) term by term, so
the two agree to round-off (tests/test_lbm.py). With [effects.pressure] zou_he the loop applies
`zou_he` (the arithmetic of partival.reference.lbm.pressure.apply) to the two boundary columns after each
step's sweep, serially, with no per-step Python (tests/test_lbm_pressure.py). Layout f[a, x, y],
y contiguous; the outer x loop is parallel (numba prange; numba.set_num_threads sets the thread
count).
A double-precision update moves 9 * 8 bytes in and 9 * 8 out: 144 B per cell.

Storage (`pair`): the two population arrays are views into one buffer, each (9, nx + px,
ny + py) with the logical lattice in [:, :nx, :ny]; the pads and the offset of the second
array are chosen (`layout`) so that the 18 memory streams of a step (9 reads, 9 writes, on
three rows) fall in distinct L1 sets. With power-of-two sizes every plane and row starts a
multiple of 4 KiB apart: all 18 streams then share one set of the 8-way L1 and alias in the
load/store unit, and the kernel ran at half speed at 1024^2 (docs/lbm.md, measured).
"""
from __future__ import annotations

import functools

import numba as nb
import numpy as np

from . import C, OPP, W

# GNU OpenMP threads scale these memory-bound kernels far better than numba's default
# 'workqueue' layer here (1024^2 BGK on two threads: 243 against 143 MLUPS, measured).
try:
    from numba.np.ufunc import omppool  # noqa: F401
    if nb.config.THREADING_LAYER == "default":
        nb.config.THREADING_LAYER = "omp"
except ImportError:
    pass

CX = np.ascontiguousarray(C[:, 0]).astype(np.int64)
CY = np.ascontiguousarray(C[:, 1]).astype(np.int64)
WT = W.copy()
OP = OPP.astype(np.int64)


@nb.njit(cache=True, fastmath=True, error_model="numpy")
def _collide_node(f, x, y, wp, wm, Fx, Fy):
    """TRT + Guo collision of node (x, y), unrolled (as partival.reference.lbm.collide):
    returns rho and the 9 post-collision populations."""
    f0 = f[0, x, y]
    f1 = f[1, x, y]
    f2 = f[2, x, y]
    f3 = f[3, x, y]
    f4 = f[4, x, y]
    f5 = f[5, x, y]
    f6 = f[6, x, y]
    f7 = f[7, x, y]
    f8 = f[8, x, y]
    rho = f0 + f1 + f2 + f3 + f4 + f5 + f6 + f7 + f8
    ux = (f1 - f3 + f5 - f6 - f7 + f8 + 0.5 * Fx) / rho
    uy = (f2 - f4 + f5 + f6 - f7 - f8 + 0.5 * Fy) / rho
    usq = 1.5 * (ux * ux + uy * uy)
    uf = ux * Fx + uy * Fy
    cu0 = 0.0
    cf0 = 0.0
    n0 = f0 - (4.0 / 9.0) * rho * (1.0 + 3.0 * cu0 + 4.5 * cu0 * cu0 - usq)
    s0 = (4.0 / 9.0) * (3.0 * (cf0 - uf) + 9.0 * cu0 * cf0)
    cu1 = ux
    cf1 = Fx
    n1 = f1 - (1.0 / 9.0) * rho * (1.0 + 3.0 * cu1 + 4.5 * cu1 * cu1 - usq)
    s1 = (1.0 / 9.0) * (3.0 * (cf1 - uf) + 9.0 * cu1 * cf1)
    cu2 = uy
    cf2 = Fy
    n2 = f2 - (1.0 / 9.0) * rho * (1.0 + 3.0 * cu2 + 4.5 * cu2 * cu2 - usq)
    s2 = (1.0 / 9.0) * (3.0 * (cf2 - uf) + 9.0 * cu2 * cf2)
    cu3 = -ux
    cf3 = -Fx
    n3 = f3 - (1.0 / 9.0) * rho * (1.0 + 3.0 * cu3 + 4.5 * cu3 * cu3 - usq)
    s3 = (1.0 / 9.0) * (3.0 * (cf3 - uf) + 9.0 * cu3 * cf3)
    cu4 = -uy
    cf4 = -Fy
    n4 = f4 - (1.0 / 9.0) * rho * (1.0 + 3.0 * cu4 + 4.5 * cu4 * cu4 - usq)
    s4 = (1.0 / 9.0) * (3.0 * (cf4 - uf) + 9.0 * cu4 * cf4)
    cu5 = ux + uy
    cf5 = Fx + Fy
    n5 = f5 - (1.0 / 36.0) * rho * (1.0 + 3.0 * cu5 + 4.5 * cu5 * cu5 - usq)
    s5 = (1.0 / 36.0) * (3.0 * (cf5 - uf) + 9.0 * cu5 * cf5)
    cu6 = -ux + uy
    cf6 = -Fx + Fy
    n6 = f6 - (1.0 / 36.0) * rho * (1.0 + 3.0 * cu6 + 4.5 * cu6 * cu6 - usq)
    s6 = (1.0 / 36.0) * (3.0 * (cf6 - uf) + 9.0 * cu6 * cf6)
    cu7 = -ux - uy
    cf7 = -Fx - Fy
    n7 = f7 - (1.0 / 36.0) * rho * (1.0 + 3.0 * cu7 + 4.5 * cu7 * cu7 - usq)
    s7 = (1.0 / 36.0) * (3.0 * (cf7 - uf) + 9.0 * cu7 * cf7)
    cu8 = ux - uy
    cf8 = Fx - Fy
    n8 = f8 - (1.0 / 36.0) * rho * (1.0 + 3.0 * cu8 + 4.5 * cu8 * cu8 - usq)
    s8 = (1.0 / 36.0) * (3.0 * (cf8 - uf) + 9.0 * cu8 * cf8)
    hp = 0.5 * wp
    hm = 0.5 * wm
    gp = 0.5 * (1.0 - 0.5 * wp)
    gm = 0.5 * (1.0 - 0.5 * wm)
    o0 = f0 - hp * (n0 + n0) - hm * (n0 - n0) + gp * (s0 + s0) + gm * (s0 - s0)
    o1 = f1 - hp * (n1 + n3) - hm * (n1 - n3) + gp * (s1 + s3) + gm * (s1 - s3)
    o2 = f2 - hp * (n2 + n4) - hm * (n2 - n4) + gp * (s2 + s4) + gm * (s2 - s4)
    o3 = f3 - hp * (n3 + n1) - hm * (n3 - n1) + gp * (s3 + s1) + gm * (s3 - s1)
    o4 = f4 - hp * (n4 + n2) - hm * (n4 - n2) + gp * (s4 + s2) + gm * (s4 - s2)
    o5 = f5 - hp * (n5 + n7) - hm * (n5 - n7) + gp * (s5 + s7) + gm * (s5 - s7)
    o6 = f6 - hp * (n6 + n8) - hm * (n6 - n8) + gp * (s6 + s8) + gm * (s6 - s8)
    o7 = f7 - hp * (n7 + n5) - hm * (n7 - n5) + gp * (s7 + s5) + gm * (s7 - s5)
    o8 = f8 - hp * (n8 + n6) - hm * (n8 - n6) + gp * (s8 + s6) + gm * (s8 - s6)
    return rho, (o0, o1, o2, o3, o4, o5, o6, o7, o8)


@nb.njit(cache=True, fastmath=True, error_model="numpy")
def _push_interior(g, x, y, o):
    """Stream an interior node's populations to x + c_a (no wrap, no wall)."""
    g[0, x, y] = o[0]
    g[1, x + 1, y] = o[1]
    g[2, x, y + 1] = o[2]
    g[3, x - 1, y] = o[3]
    g[4, x, y - 1] = o[4]
    g[5, x + 1, y + 1] = o[5]
    g[6, x - 1, y + 1] = o[6]
    g[7, x - 1, y - 1] = o[7]
    g[8, x + 1, y - 1] = o[8]


@nb.njit(cache=True, fastmath=True, error_model="numpy")
def _push_boundary(g, x, y, o, rho, nx, ny, walls_y, walls_x, u_top, u_bottom):
    """Stream a node next to the domain edge: across a wall, bounce back into the node with the
    moving-wall term (top and bottom walls own the corners); otherwise wrap periodically."""
    for a in range(9):
        xd = x + CX[a]
        yd = y + CY[a]
        if walls_y and (yd < 0 or yd >= ny):
            uw = u_bottom if yd < 0 else u_top
            g[OP[a], x, y] = o[a] + 6 * WT[OP[a]] * rho * CX[OP[a]] * uw
        elif walls_x and (xd < 0 or xd >= nx):
            g[OP[a], x, y] = o[a]
        else:
            if xd < 0:
                xd += nx
            elif xd >= nx:
                xd -= nx
            if yd < 0:
                yd += ny
            elif yd >= ny:
                yd -= ny
            g[a, xd, yd] = o[a]


def _collide_stream(f, g, nx, ny, wp, wm, Fx, Fy, walls_y, walls_x, u_top, u_bottom):
    """g <- stream(collide(f)) on the lattice [:, :nx, :ny] of f, g (9, >= nx, >= ny) float64,
    ny >= 2. Interior rows take the branch-free path, the edges the wall/wrap path."""
    for xq in nb.prange(nx):
        # int64 indices everywhere (prange's is unsigned, a constant 0 a literal): one compiled
        # variant of each node function, not four
        x, y0 = np.int64(xq), np.int64(0)
        edge = x == 0 or x == nx - 1
        rho, o = _collide_node(f, x, y0, wp, wm, Fx, Fy)
        _push_boundary(g, x, y0, o, rho, nx, ny, walls_y, walls_x, u_top, u_bottom)
        if edge:
            for y in range(1, ny - 1):
                rho, o = _collide_node(f, x, y, wp, wm, Fx, Fy)
                _push_boundary(g, x, y, o, rho, nx, ny, walls_y, walls_x, u_top, u_bottom)
        else:
            for y in range(1, ny - 1):
                rho, o = _collide_node(f, x, y, wp, wm, Fx, Fy)
                _push_interior(g, x, y, o)
        rho, o = _collide_node(f, x, ny - 1, wp, wm, Fx, Fy)
        _push_boundary(g, x, ny - 1, o, rho, nx, ny, walls_y, walls_x, u_top, u_bottom)


def _run(kernel):
    """A jitted loop of n kernel steps with buffer swaps (no per-step Python dispatch)."""
    def run(f, g, nx, ny, n, wp, wm, Fx, Fy, walls_y, walls_x, u_top, u_bottom):
        for _ in range(n):
            kernel(f, g, nx, ny, wp, wm, Fx, Fy, walls_y, walls_x, u_top, u_bottom)
            f, g = g, f
        return f
    return nb.njit(cache=True, error_model="numpy")(run)


@nb.njit(cache=True, error_model="numpy")
def _extrapolate(f, col, inner, row, rho_b):
    """Non-equilibrium extrapolation of corner node (col, row) from (inner, row), all nine
    populations, as partival.reference.lbm.pressure._extrapolate (Guo, Zheng & Shi 2002):
    f = f^eq(rho_b, u_inner) + f_inner - f^eq(rho_inner, u_inner)."""
    rho = 0.0
    jx = 0.0
    jy = 0.0
    for a in range(9):
        rho += f[a, inner, row]
        jx += CX[a] * f[a, inner, row]
        jy += CY[a] * f[a, inner, row]
    ux = jx / rho
    uy = jy / rho
    usq = 1.5 * (ux * ux + uy * uy)
    for a in range(9):
        cu = CX[a] * ux + CY[a] * uy
        e = WT[a] * (1.0 + 3.0 * cu + 4.5 * cu * cu - usq)
        f[a, col, row] = rho_b * e + f[a, inner, row] - rho * e


@nb.njit(cache=True, error_model="numpy")
def zou_he(f, nx, ny, rho_in, rho_out, zou_he_corners):
    """Zou & He 1997 inlet (x = 0, rho_in) and outlet (x = nx - 1, rho_out) on the lattice
    [:, :nx, :ny] of f after the fused step (streamed, walls bounced back), in place: the
    arithmetic of partival.reference.lbm.pressure.apply term by term. Rows 1 .. ny-2 always; the four
    corners by Zou-He too if zou_he_corners, else (first, from the streamed state) by the
    non-equilibrium extrapolation. Serial: two columns of ny nodes."""
    lo, hi = 0, ny
    if not zou_he_corners:
        for col, inner, rho_b in ((0, 1, rho_in), (nx - 1, nx - 2, rho_out)):
            _extrapolate(f, col, inner, 0, rho_b)
            _extrapolate(f, col, inner, ny - 1, rho_b)
        lo, hi = 1, ny - 1
    e = nx - 1
    for y in range(lo, hi):
        ux = 1.0 - (f[0, 0, y] + f[2, 0, y] + f[4, 0, y]
                    + 2 * (f[3, 0, y] + f[6, 0, y] + f[7, 0, y])) / rho_in
        ru = rho_in * ux
        half = 0.5 * (f[2, 0, y] - f[4, 0, y])
        f[1, 0, y] = f[3, 0, y] + 2.0 / 3.0 * ru
        f[5, 0, y] = f[7, 0, y] - half + ru / 6.0
        f[8, 0, y] = f[6, 0, y] + half + ru / 6.0
        ux = -1.0 + (f[0, e, y] + f[2, e, y] + f[4, e, y]
                     + 2 * (f[1, e, y] + f[5, e, y] + f[8, e, y])) / rho_out
        ru = rho_out * ux
        half = 0.5 * (f[2, e, y] - f[4, e, y])
        f[3, e, y] = f[1, e, y] - 2.0 / 3.0 * ru
        f[7, e, y] = f[5, e, y] + half - ru / 6.0
        f[6, e, y] = f[8, e, y] - half - ru / 6.0


def _run_pressure(kernel):
    """The loop of `_run` with the pressure boundary (zou_he) applied to each step's result,
    after the kernel's (possibly parallel) sweep has finished."""
    def run(f, g, nx, ny, n, wp, wm, Fx, Fy, walls_y, walls_x, u_top, u_bottom,
            rho_in, rho_out, zou_he_corners):
        for _ in range(n):
            kernel(f, g, nx, ny, wp, wm, Fx, Fy, walls_y, walls_x, u_top, u_bottom)
            zou_he(g, nx, ny, rho_in, rho_out, zou_he_corners)
            f, g = g, f
        return f
    return nb.njit(cache=True, error_model="numpy")(run)


collide_stream = nb.njit(parallel=True, cache=True, fastmath=True, error_model="numpy")(_collide_stream)
collide_stream_serial = nb.njit(cache=True, fastmath=True, error_model="numpy")(_collide_stream)
run_parallel = _run(collide_stream)
run_serial = _run(collide_stream_serial)
run_pressure_parallel = _run_pressure(collide_stream)
run_pressure_serial = _run_pressure(collide_stream_serial)
PARALLEL_CELLS = 128 * 128  # below this a parallel region costs more than it saves


@nb.njit(inline="always", fastmath=True, error_model="numpy")
def _bgk_node(f, g, x, xm, xp, y, ym, yp, omega):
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


@nb.njit(parallel=True, fastmath=True, error_model="numpy", cache=True, boundscheck=False)
def periodic_bgk(f, g, nx, ny, omega):
    """Periodic D2Q9 BGK without force, written for speed (the benchmark's kernel): pull the
    populations from x - c_a, collide, store; g <- collide(stream(f)) in pull form, which equals
    stream(collide(.)) shifted by half a step, on the lattice [:, :nx, :ny] of f, g. The
    interior rows in y are branch-free (AVX2: 4 cells an instruction, docs/lbm.md)."""
    for x in nb.prange(nx):
        xm = x - 1 if x > 0 else nx - 1
        xp = x + 1 if x < nx - 1 else 0
        _bgk_node(f, g, x, xm, xp, 0, ny - 1, 1, omega)
        for y in range(1, ny - 1):
            _bgk_node(f, g, x, xm, xp, y, y - 1, y + 1, omega)
        _bgk_node(f, g, x, xm, xp, ny - 1, ny - 2, 0, omega)


@nb.njit(cache=True, error_model="numpy")
def run_periodic_bgk(f, g, nx, ny, n, omega):
    """n steps of periodic_bgk with buffer swaps; returns the current buffer."""
    for _ in range(n):
        periodic_bgk(f, g, nx, ny, omega)
        f, g = g, f
    return f


L1_SETS, LINE = 64, 64  # a 32 KiB 8-way L1 of 64-byte lines (x86-64 since 2010; Zen 3 too)


def _streams(nxp, nyp, delta, pull):
    """Byte offsets (mod 4 KiB) of the 18 memory streams of a kernel at cell (1, 1), the
    written array starting delta doubles after the read one: the pull kernel reads f_a at
    x - c_a and writes g_a at x, the push kernel reads f_a at x and writes g_a at x + c_a."""
    P = nxp * nyp
    s, w = (-1, 0) if pull else (0, 1)
    reads = [a * P + (1 + s * CX[a]) * nyp + 1 + s * CY[a] for a in range(9)]
    writes = [delta + a * P + (1 + w * CX[a]) * nyp + 1 + w * CY[a] for a in range(9)]
    return (8 * np.asarray(reads + writes)) % 4096


@functools.lru_cache(maxsize=64)
def layout(nx: int, ny: int) -> tuple[int, int, int]:
    """(nx + px, ny + py, goff): the padded plane shape and the gap (doubles) between the two
    arrays, smallest pads first, that put each of the 18 streams of either kernel, in either
    direction (the arrays swap every step), in an L1 set of its own."""
    best = None
    for pad in range(0, 32):
        for px in range(0, pad + 1):
            nxp, nyp = nx + px, ny + pad - px
            for goff in range(0, 512, 8):  # whole cache lines
                d = 9 * nxp * nyp + goff
                worst = max(np.bincount((_streams(nxp, nyp, dd, pull) // LINE) % L1_SETS, minlength=L1_SETS).max()
                            for pull in (True, False) for dd in (d, -d))
                if best is None or worst < best[0]:
                    best = (worst, nxp, nyp, goff)
                if best[0] == 1:
                    return best[1:]
    return best[1:]


def pair(nx: int, ny: int):
    """Two population arrays (9, nx + px, ny + py) float64, C-contiguous views of one buffer
    laid out by `layout`; the lattice is [:, :nx, :ny] of each."""
    nxp, nyp, goff = layout(nx, ny)
    size = 9 * nxp * nyp
    buf = np.empty(2 * size + goff)
    return buf[:size].reshape(9, nxp, nyp), buf[size + goff:2 * size + goff].reshape(9, nxp, nyp)


def stepper(lat):
    """advance(f, n) -> f after n fused steps, for the lattice's terms (partival.reference.lbm.Lattice)."""
    if getattr(lat, "openings", None) is not None or getattr(lat, "body", None) is not None:
        from . import kernels_body  # the inlet, outlet and body wall inside the loop
        return kernels_body.stepper(lat)
    args = (float(lat.omega_plus), float(lat.omega_minus), float(lat.force[0]), float(lat.force[1]),
            bool(lat.walls), bool(lat.walls_x), float(lat.u_top), float(lat.u_bottom))

    parallel = lat.nx * lat.ny >= PARALLEL_CELLS
    run = run_parallel if parallel else run_serial
    if lat.pressure is not None:  # effects.pressure zou_he (partival.reference.lbm.pressure)
        run = run_pressure_parallel if parallel else run_pressure_serial
        args += (float(lat.pressure[0]), float(lat.pressure[1]), lat.corners == "zou_he")
    nx, ny = lat.nx, lat.ny
    a, b = pair(nx, ny)
    state = {"view": None}

    def advance(f, n):
        """f (9, nx, ny) -> after n steps; the returned view lives in the padded storage and
        is used in place when handed back (no copy between chunks)."""
        if f is not state["view"]:
            a[:, :nx, :ny] = f
            src, dst = a, b
        else:
            src, dst = (a, b) if state["src"] is a else (b, a)
        out = run(src, dst, nx, ny, n, *args)
        state["src"], state["view"] = out, out[:, :nx, :ny]
        return state["view"]

    return advance
