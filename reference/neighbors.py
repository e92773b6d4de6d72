"""Neighbour search the chapter's way (section 10.2.5, "O(N^2) particle interactions, O(N) sort").

1. a bin index per particle: the lexicographic index of the cubic bin holding it;
2. a counting sort of the particles into the bins (one pass to count, one to scatter);
3. a cumulative sum of the counts gives each bin's start pointer;
4. each particle meets only the particles of its own and the 26 adjacent bins.

Bins have side >= the cutoff, so no pair closer than the cutoff is missed; every step is O(N)
at fixed density. Boxes are periodic or open per dimension; periodic distances use the minimum
image (the cutoff must stay below half of every periodic box length).

Steps 1-3 are numpy (np.bincount, np.cumsum) plus a compiled counting-sort scatter; step 4 is
either numpy candidate arrays (`candidate_pairs`, any d) or a compiled loop over the sorted
particles (`_binned_pairs`, 3D, the default); both give the same pairs (tests/test_neighbors.py).

Arrays: x (N, d) positions, m; box_lo, box_hi (d,); periodic (d,) bools; pairs (P, 2) with i < j.
"""
from __future__ import annotations

import itertools

import numpy as np

from .lazyjit import HAVE_NUMBA, lazy_njit

if HAVE_NUMBA:  # the kernels compile on their first call (partival.reference.lazyjit)

    @lazy_njit(cache=True)
    def _scatter(cell, start, n):
        """Counting-sort scatter: order[ptr[cell[i]]++] = i, in particle order (stable)."""
        ptr = start.copy()
        order = np.empty(n, np.int64)
        for i in range(n):
            c = cell[i]
            order[ptr[c]] = i
            ptr[c] += 1
        return order

    @lazy_njit(cache=True)
    def _bin_of(x, origin, size, shape, periodic):
        """Step 1 compiled: ijk (N, d) and the lexicographic bin index (N,) of each particle
        (folded on periodic axes, clipped on open ones); numpy's (N, d) broadcasts with d = 2
        or 3 cost ~20x this loop."""
        n, d = x.shape
        ijk = np.empty((n, d), np.int64)
        cell = np.empty(n, np.int64)
        for i in range(n):
            lin = 0
            for a in range(d):
                c = int(np.floor((x[i, a] - origin[a]) / size[a]))
                if periodic[a]:
                    c %= shape[a]
                else:
                    c = min(max(c, 0), shape[a] - 1)
                ijk[i, a] = c
                lin = lin * shape[a] + c
            cell[i] = lin
        return ijk, cell

    @lazy_njit(cache=True)
    def _bin_all(x, cutoff, box_lo, length, periodic):
        """Steps 1-3 in one compiled pass (numpy's small-array calls and (N, d) broadcasts
        cost more than the sort itself at N ~ 1e4): the bin grid (shape, size, origin; open
        axes span the particles present), each particle's bin, the counts, their cumulative
        sum (start) and the counting-sort scatter (order)."""
        n, d = x.shape
        shape, size, origin = np.empty(d, np.int64), np.empty(d), np.empty(d)
        for a in range(d):
            if periodic[a]:
                lo, span = box_lo[a], length[a]
            else:
                lo, hi = x[0, a], x[0, a]
                for i in range(n):
                    lo, hi = min(lo, x[i, a]), max(hi, x[i, a])
                span = hi - lo
            shape[a] = max(1, int(np.floor(span / cutoff)))
            size[a] = span / shape[a] if span > 0 else 1.0
            origin[a] = lo
        ijk, cell = _bin_of(x, origin, size, shape, periodic)
        nb = 1
        for a in range(d):
            nb *= shape[a]
        start = np.zeros(nb + 1, np.int64)
        for i in range(n):
            start[cell[i] + 1] += 1
        for b in range(nb):
            start[b + 1] += start[b]  # cumulative sum -> bin pointers
        return shape, size, origin, ijk, cell, start, _scatter(cell, start[:-1], n)

    @lazy_njit(cache=True, inline="always")
    def _wrap(c, n, periodic):
        """Bin coordinate c folded into [0, n) on a periodic axis; -1 outside an open one."""
        if periodic:
            return c % n
        return c if 0 <= c < n else -1

    @lazy_njit(cache=True)
    def _binned_pairs(x, ijk, shape, periodic, start, order, length, cut2, radii, skin, use_radii):
        """Steps 3-4 compiled: for each particle i, the distinct neighbour bins (27, fewer when
        a periodic axis has < 3 bins), the j > i in them within the cutoff; rows sorted (i, j)."""
        n = x.shape[0]
        xs = np.empty((n, 3))
        for p in range(n):
            for d in range(3):
                xs[p, d] = x[order[p], d]
        counts = np.zeros(n, np.int64)
        out_j = np.empty(0, np.int64)
        for sweep in range(2):
            if sweep == 1:
                offs = np.zeros(n + 1, np.int64)
                offs[1:] = np.cumsum(counts)
                out_j = np.empty(offs[n], np.int64)
            nb = np.empty(27, np.int64)
            buf = np.empty(n, np.int64)
            for p in range(n):  # in bin order: the bins' particles are contiguous in xs
                i = order[p]
                m = 0
                for a in range(-1, 2):
                    for b in range(-1, 2):
                        for c in range(-1, 2):
                            c0 = _wrap(ijk[i, 0] + a, shape[0], periodic[0])
                            c1 = _wrap(ijk[i, 1] + b, shape[1], periodic[1])
                            c2 = _wrap(ijk[i, 2] + c, shape[2], periodic[2])
                            if c0 < 0 or c1 < 0 or c2 < 0:
                                continue
                            lin = (c0 * shape[1] + c1) * shape[2] + c2
                            dup = False
                            for q in range(m):
                                if nb[q] == lin:
                                    dup = True
                            if not dup:
                                nb[m] = lin
                                m += 1
                k = 0
                for q in range(m):
                    for s in range(start[nb[q]], start[nb[q] + 1]):
                        j = order[s]
                        if j <= i:
                            continue
                        r2 = 0.0
                        for d in range(3):
                            dd = xs[p, d] - xs[s, d]
                            if periodic[d]:
                                dd -= length[d] * np.round(dd / length[d])
                            r2 += dd * dd
                        cut = cut2
                        if use_radii:
                            cc = radii[i] + radii[j] + skin
                            cut = cc * cc
                        if r2 < cut:
                            buf[k] = j
                            k += 1
                if sweep == 0:
                    counts[i] = k
                else:
                    out_j[offs[i]:offs[i] + k] = np.sort(buf[:k])
        pairs = np.empty((out_j.shape[0], 2), np.int64)
        for i in range(n):
            for s in range(offs[i], offs[i + 1]):
                pairs[s, 0] = i
                pairs[s, 1] = out_j[s]
        return pairs
else:  # pragma: no cover - numba is a dependency; the stable sort is equivalent

    def _scatter(cell, start, n):
        return np.argsort(cell, kind="stable")


class Bins:
    """The binned particle index: `order` (N,) particle ids sorted by bin, `start` (nbins+1,)
    pointers (bin b holds order[start[b]:start[b+1]]), `cell` (N,) bin of each particle,
    `shape` (d,) bins per dimension."""

    def __init__(self, x, cutoff, box_lo, box_hi, periodic):
        x = np.ascontiguousarray(x, float)  # one compiled variant (C), not one a layout
        self.n, self.d = x.shape
        self.lo, self.hi = np.asarray(box_lo, float), np.asarray(box_hi, float)
        self.periodic = np.asarray(periodic, bool)
        length = self.hi - self.lo
        if HAVE_NUMBA and self.n:
            (self.shape, self.size, self.origin, self.ijk, self.cell, self.start,
             self.order) = _bin_all(x, float(cutoff), self.lo, length, self.periodic)
            return
        # open dimensions: bins span the particles actually present
        xmin = np.array([x[:, a].min() for a in range(self.d)]) if self.n else self.lo
        xmax = np.array([x[:, a].max() for a in range(self.d)]) if self.n else self.hi
        lo = np.where(self.periodic, self.lo, xmin)
        span = np.where(self.periodic, length, xmax - lo)
        self.shape = np.maximum(1, np.floor(span / cutoff).astype(np.int64))
        self.shape = np.where(self.periodic | (span > 0), self.shape, 1)
        self.size = np.where(span > 0, span / self.shape, 1.0)
        self.origin = lo
        ijk = np.floor((x - lo) / self.size).astype(np.int64)
        self.ijk = np.where(self.periodic, ijk % self.shape, np.clip(ijk, 0, self.shape - 1))
        self.cell = self.linear(self.ijk)
        nb = int(np.prod(self.shape))
        counts = np.bincount(self.cell, minlength=nb)
        self.start = np.zeros(nb + 1, np.int64)
        np.cumsum(counts, out=self.start[1:])  # cumulative sum -> bin pointers
        self.order = _scatter(self.cell, self.start[:-1], self.n)

    def linear(self, ijk):
        """Lexicographic bin index (..., d) -> (...): ((i * ny) + j) * nz + k."""
        out = np.zeros(ijk.shape[:-1], np.int64)
        for a in range(self.d):
            out = out * self.shape[a] + ijk[..., a]
        return out


def minimum_image(dx, length, periodic):
    """Displacements (P, d) folded into [-L/2, L/2] along periodic dimensions."""
    safe = np.where(periodic, length, 1.0)  # open axes may have zero length: no division there
    return np.where(periodic, dx - length * np.round(dx / safe), dx)


def candidate_pairs(bins: Bins):
    """All (i, j), i < j, of particles in the same or adjacent bins: (P, 2) int64."""
    d, shape = bins.d, bins.shape
    offsets = np.array(list(itertools.product((-1, 0, 1), repeat=d)), np.int64)
    si, sj = [], []
    ids = np.arange(bins.n)
    for off in offsets:
        nbr = bins.ijk + off
        ok = np.ones(bins.n, bool)
        wrapped = np.where(bins.periodic, nbr % shape, nbr)
        ok &= np.all(bins.periodic | ((nbr >= 0) & (nbr < shape)), axis=1)
        # periodic dimensions with < 3 bins: offsets alias the same bin; keep one of them
        alias = bins.periodic & (shape < 3) & (off != 0)
        if np.any(alias & ((off == 1) | (shape == 1))):
            continue
        b = bins.linear(np.where(ok[:, None], wrapped, 0))
        cnt = np.where(ok, bins.start[b + 1] - bins.start[b], 0)
        total = int(cnt.sum())
        if total == 0:
            continue
        i = np.repeat(ids, cnt)
        first = np.repeat(bins.start[b] - np.concatenate(([0], np.cumsum(cnt)[:-1])), cnt)
        j = bins.order[first + np.arange(total)]
        keep = i < j
        si.append(i[keep])
        sj.append(j[keep])
    if not si:
        return np.empty((0, 2), np.int64)
    return np.stack([np.concatenate(si), np.concatenate(sj)], axis=1)


def pairs_within(x, cutoff, box_lo, box_hi, periodic, radii=None, skin=0.0, compiled=True):
    """Pairs (P, 2), i < j, sorted lexicographically, with |x_i - x_j| < cutoff_ij.

    cutoff_ij = cutoff when radii is None, else r_i + r_j + skin (cutoff must then be >= the
    largest r_i + r_j + skin). O(N) at fixed density: binning, counting sort, cumulative sum.
    compiled: the pair loop in numba (3D); else the numpy candidate arrays (same pairs).
    """
    x = np.ascontiguousarray(x, float)  # one compiled variant (C), not one a layout
    if len(x) < 2:
        return np.empty((0, 2), np.int64)
    bins = Bins(x, cutoff, box_lo, box_hi, periodic)
    if compiled and HAVE_NUMBA and bins.d == 3:
        length = bins.hi - bins.lo
        r = np.zeros(len(x)) if radii is None else np.asarray(radii, float)
        return _binned_pairs(x, bins.ijk, bins.shape, bins.periodic, bins.start, bins.order, length,
                             float(cutoff) ** 2, r, float(skin), radii is not None)
    p = candidate_pairs(bins)
    length = bins.hi - bins.lo
    dx = minimum_image(x[p[:, 0]] - x[p[:, 1]], length, bins.periodic)
    r2 = np.einsum("pd,pd->p", dx, dx)
    cut = cutoff if radii is None else radii[p[:, 0]] + radii[p[:, 1]] + skin
    p = p[r2 < cut * cut]
    return p[np.lexsort((p[:, 1], p[:, 0]))]


def pairs_all(x, cutoff, box_lo, box_hi, periodic):
    """The O(N^2) reference search: every pair (i < j) tested, (P, 2) sorted."""
    x = np.asarray(x, float)
    i, j = np.triu_indices(len(x), 1)
    dx = minimum_image(x[i] - x[j], np.asarray(box_hi, float) - np.asarray(box_lo, float),
                       np.asarray(periodic, bool))
    keep = np.einsum("pd,pd->p", dx, dx) < cutoff * cutoff
    return np.stack([i[keep], j[keep]], axis=1).astype(np.int64)


# --- a half neighbour list for pair-force loops (molecular dynamics) -----------------------
#
# The same O(N) steps 1-3 (Bins, with bins of half the cutoff) and a compiled step 4 over a
# half stencil: each bin meets itself and 62 of the 124 bins within two bins of it, so every
# pair is tested once, with no per-particle sort. For each home bin the stencil's particles
# are first gathered into one contiguous buffer, which its particles then sweep. The list is
# kept in bin order (CSR rows p = 0..N-1 are the particles order[p]; entries are bin-order
# indices s), so a force loop over it reads positions that lie close in memory.

_HALF = np.array([o for o in itertools.product(range(-2, 3), repeat=3) if o > (0, 0, 0)], np.int64)

if HAVE_NUMBA:
    @lazy_njit(cache=True, inline="always")
    def _fold(d, length, half):
        """d in (-L, L) folded to the minimum image, branch-free (length 0: an open axis)."""
        return d - length * (np.float64(d > half) - np.float64(d < -half))

    @lazy_njit(cache=True)
    def _half_list(xs, shape, periodic, start, length, cut2, stencil, cap, buf):
        """Rows p of the CSR half list over bin-ordered positions xs (N, 3), wrapped into the
        box along periodic axes: (rowptr (N+1,), nbr (P,) int32 bin-order indices, ok);
        ok is False when cap entries do not suffice. buf: room for one stencil's particles."""
        n = xs.shape[0]
        rowptr = np.zeros(n + 1, np.int64)
        nbr = np.empty(cap, np.int32)
        L0, L1, L2 = length[0] * periodic[0], length[1] * periodic[1], length[2] * periodic[2]
        h0, h1, h2 = 0.5 * length[0], 0.5 * length[1], 0.5 * length[2]
        bx, by, bz = np.empty(buf), np.empty(buf), np.empty(buf)
        bs, r2 = np.empty(buf, np.int32), np.empty(buf)
        k = 0
        for b in range(shape[0] * shape[1] * shape[2]):
            c0, c1, c2 = b // (shape[1] * shape[2]), (b // shape[2]) % shape[1], b % shape[2]
            m = 0
            for q in range(stencil.shape[0] + 1):  # q = 0: the home bin itself, first
                if q == 0:
                    bb = b
                else:
                    e0 = _wrap(c0 + stencil[q - 1, 0], shape[0], periodic[0])
                    e1 = _wrap(c1 + stencil[q - 1, 1], shape[1], periodic[1])
                    e2 = _wrap(c2 + stencil[q - 1, 2], shape[2], periodic[2])
                    if e0 < 0 or e1 < 0 or e2 < 0:
                        continue
                    bb = (e0 * shape[1] + e1) * shape[2] + e2
                for s in range(start[bb], start[bb + 1]):
                    bx[m], by[m], bz[m], bs[m] = xs[s, 0], xs[s, 1], xs[s, 2], s
                    m += 1
            for a in range(start[b + 1] - start[b]):  # the home bin's particles are bs[:own]
                p = start[b] + a
                rowptr[p] = k
                x0, x1, x2 = xs[p, 0], xs[p, 1], xs[p, 2]
                for j in range(a + 1, m):  # distances first (vectorisable), then compaction
                    d0 = _fold(x0 - bx[j], L0, h0)
                    d1 = _fold(x1 - by[j], L1, h1)
                    d2 = _fold(x2 - bz[j], L2, h2)
                    r2[j] = d0 * d0 + d1 * d1 + d2 * d2
                if k + m > cap:
                    return rowptr, nbr, False
                for j in range(a + 1, m):
                    nbr[k] = bs[j]
                    k += r2[j] < cut2  # branch-free append
        rowptr[n] = k
        return rowptr, nbr[:k], True

    @lazy_njit(cache=True)
    def _half_all(x, periodic, length, cut2):
        """The half list of a box too small for three bins: every pair i < j tested, O(N^2)
        (then N < 27 cutoff^3 rho); rows are particles, entries particle ids."""
        n = x.shape[0]
        L0, L1, L2 = length[0] * periodic[0], length[1] * periodic[1], length[2] * periodic[2]
        h0, h1, h2 = 0.5 * length[0], 0.5 * length[1], 0.5 * length[2]
        rowptr = np.zeros(n + 1, np.int64)
        nbr = np.empty(n * (n - 1) // 2, np.int32)
        k = 0
        for i in range(n):
            rowptr[i] = k
            for j in range(i + 1, n):
                d0 = _fold(x[i, 0] - x[j, 0], L0, h0)
                d1 = _fold(x[i, 1] - x[j, 1], L1, h1)
                d2 = _fold(x[i, 2] - x[j, 2], L2, h2)
                nbr[k] = j
                k += (d0 * d0 + d1 * d1 + d2 * d2) < cut2
        rowptr[n] = k
        return rowptr, nbr[:k].copy()


def wrap(x, box_lo, box_hi, periodic):
    """Positions (N, d) folded into [lo, hi) along the periodic axes."""
    lo, length = np.asarray(box_lo, float), np.asarray(box_hi, float) - np.asarray(box_lo, float)
    return np.where(periodic, lo + np.mod(x - lo, length), x)


def half_list(x, cutoff, box_lo, box_hi, periodic):
    """A half neighbour list of the pairs closer than `cutoff`, each pair once (3D).

    Returns (order (N,) particle ids in bin order, rowptr (N+1,), nbr (P,) int32): row p
    holds the bin-order indices s of the partners of particle order[p]. Bins of side
    >= cutoff/2 need >= 5 of them along every periodic axis (cutoff <= L/2.5) so that the
    stencil's bins are distinct; a smaller periodic box tests all pairs (compiled); without
    numba or in 1D/2D the list comes from pairs_within. Every branch gives the same pairs
    (tests/test_md.py).
    """
    xw = wrap(np.asarray(x, float), box_lo, box_hi, np.asarray(periodic, bool))
    bins = Bins(xw, 0.5 * cutoff, box_lo, box_hi, periodic)
    n, length = len(xw), bins.hi - bins.lo
    if not HAVE_NUMBA or bins.d != 3:
        return _half_from_pairs(xw, cutoff, Bins(xw, cutoff, box_lo, box_hi, periodic))
    if np.any(bins.periodic & (bins.shape < 5)):
        return (np.arange(n), *_half_all(xw, bins.periodic, length, float(cutoff) ** 2))
    xs = xw[bins.order]
    buf = int(np.diff(bins.start).max()) * (len(_HALF) + 1) + 1
    expect = 2.0 * np.pi / 3.0 * cutoff ** 3 * n / max(float(np.prod(length)), 1e-300)
    cap = int(n * (1.3 * expect + 8)) + buf
    while True:
        rowptr, nbr, ok = _half_list(xs, bins.shape, bins.periodic, bins.start, length,
                                     float(cutoff) ** 2, _HALF, cap, buf)
        if ok:
            return bins.order, rowptr, nbr
        cap *= 2


def _half_from_pairs(x, cutoff, bins):
    """half_list's result from the sorted pairs of pairs_within (no numba, or not 3D)."""
    p = pairs_within(x, cutoff, bins.lo, bins.hi, bins.periodic)
    order = np.arange(len(x))
    rowptr = np.zeros(len(x) + 1, np.int64)
    np.cumsum(np.bincount(p[:, 0], minlength=len(x)), out=rowptr[1:])
    return order, rowptr, p[:, 1].astype(np.int32)


# --- the half list with periodic images (molecular dynamics' fast path) ---------------------
#
# The half list above folds every pair to the minimum image on every step. In a fully periodic
# box whose bins tile it exactly, the image of each pair is known when the list is built: a
# stencil bin reached across a face is its wrapped bin shifted by a box length. The partners
# across a face become ghosts (a bin-order atom plus a fixed shift, numbered N, N+1, ... after
# the atoms), so a force loop reads plain differences x_p - x_s with no image arithmetic; it
# stays exact as long as no atom has moved half the distance between the list's reach and the
# cutoff (the list's own validity condition), since the shift is then the minimum image.

if HAVE_NUMBA:
    @lazy_njit(cache=True)
    def _image_tables(shape):
        """wrapped[a, c + 2], image[a, c + 2] for a bin coordinate c in [-2, shape + 2):
        its bin in [0, shape) and the box shift (-1, 0, 1) of the image; lookups, so that no
        integer division runs per stencil bin."""
        wrapped = np.empty((3, shape.max() + 4), np.int64)
        image = np.zeros((3, shape.max() + 4), np.int64)
        for a in range(3):
            for c in range(-2, shape[a] + 2):
                w = (c + shape[a]) % shape[a]
                wrapped[a, c + 2], image[a, c + 2] = w, (c - w) // shape[a]
        return wrapped, image

    @lazy_njit(cache=True)
    def _ghost_keys(shape, stencil):
        """The (image, bin) pairs the half stencil reaches across a face, as keys code * nbins +
        bin in increasing order (code = (i0 + 1) * 9 + (i1 + 1) * 3 + i2 + 1 of the image shift
        (i0, i1, i2); 13, no shift, is never a ghost). Geometry only: one set per bin grid."""
        nbins = shape[0] * shape[1] * shape[2]
        wrapped, image = _image_tables(shape)
        used = np.zeros(27 * nbins, np.bool_)
        for c0 in range(shape[0]):
            for c1 in range(shape[1]):
                for c2 in range(shape[2]):
                    if 2 <= c0 < shape[0] - 2 and 2 <= c1 < shape[1] - 2 and 2 <= c2 < shape[2] - 2:
                        continue  # an inner bin's stencil crosses no face
                    for q in range(stencil.shape[0]):
                        o0, o1, o2 = c0 + stencil[q, 0] + 2, c1 + stencil[q, 1] + 2, c2 + stencil[q, 2] + 2
                        code = (image[0, o0] + 1) * 9 + (image[1, o1] + 1) * 3 + image[2, o2] + 1
                        if code != 13:
                            used[code * nbins + (wrapped[0, o0] * shape[1] + wrapped[1, o1]) * shape[2]
                                 + wrapped[2, o2]] = True
        return np.nonzero(used)[0]

    @lazy_njit(cache=True)
    def _ghosts(keys, nbins, start, length):
        """The ghosts of _ghost_keys numbered in key order, so that the ghosts of consecutive bins
        of one image are consecutive: first (nbins * 27,) the ghost number of bin b's first atom
        in image code at b * 27 + code, or -1; src (G,) their bin-order atoms, shift (G, 3)
        their displacement."""
        first = np.full(nbins * 27, -1, np.int64)
        ng = 0
        for key in keys:
            bb = key % nbins
            first[bb * 27 + key // nbins] = ng
            ng += start[bb + 1] - start[bb]
        src, shift = np.empty(ng, np.int64), np.empty((ng, 3))
        for key in keys:
            bb, code = key % nbins, key // nbins
            g = first[bb * 27 + code]
            for s in range(start[bb], start[bb + 1]):
                src[g] = s
                shift[g, 0] = (code // 9 - 1) * length[0]
                shift[g, 1] = (code // 3 % 3 - 1) * length[1]
                shift[g, 2] = (code % 3 - 1) * length[2]
                g += 1
        return first, src, shift

    @lazy_njit(cache=True)
    def _fold_all(x, length):
        """Positions (N, 3) folded into the periodic box: x - L floor(x / L)."""
        xw = np.empty_like(x)
        for i in range(x.shape[0]):
            for a in range(3):
                xw[i, a] = x[i, a] - length[a] * np.floor(x[i, a] / length[a])
        return xw

    @lazy_njit(cache=True)
    def _to_bins(x, xw, ijk, size, length, order):
        """(xs, unwrap) in bin order: each folded atom at the image nearest its bin's centre (a
        folded coordinate that rounds to L lands in bin 0, one a hair below 0 in the last bin;
        the stencil's geometry needs the atom where its bin is), and x - xs."""
        n = x.shape[0]
        xs, unwrap = np.empty((n, 3)), np.empty((n, 3))
        for p in range(n):
            i = order[p]
            for a in range(3):
                xs[p, a] = xw[i, a] - length[a] * np.round((xw[i, a] - (ijk[i, a] + 0.5) * size[a]) / length[a])
                unwrap[p, a] = x[i, a] - xs[p, a]
        return xs, unwrap

    @lazy_njit(cache=True)
    def _half_list_images(xs, shape, start, length, cut2, columns, first, cap, buf):
        """The CSR half list over bin-ordered positions xs (N, 3) wrapped into a fully periodic
        box, with the ghosts of _ghosts: (rowptr (N+1,), nbr (P,) int32, ok). Entries s < N are
        atoms, s >= N the ghost s - N; ok is False when cap entries do not suffice. The stencil is
        gathered by columns (bins of fixed x and y, z fastest): each run of one z image is one
        contiguous range of xs, and of ghosts (_ghosts numbers them so), not five bins' loops."""
        n = xs.shape[0]
        wrapped, image = _image_tables(shape)
        rowptr = np.zeros(n + 1, np.int64)
        nbr = np.empty(cap, np.int32)
        bx, by, bz_ = np.empty(buf), np.empty(buf), np.empty(buf)
        bs = np.empty(buf, np.int32)
        k = 0
        for c0 in range(shape[0]):
            for c1 in range(shape[1]):
                for c2 in range(shape[2]):
                    b = (c0 * shape[1] + c1) * shape[2] + c2
                    m = 0
                    for col in range(columns.shape[0]):  # col 0: the home bin itself first, then the bins above it
                        o0, o1 = c0 + columns[col, 0] + 2, c1 + columns[col, 1] + 2
                        E0, E1, i0, i1 = wrapped[0, o0], wrapped[1, o1], image[0, o0], image[1, o1]
                        z, zhi = (c2, c2 + 2) if col == 0 else (c2 - 2, c2 + 2)
                        while z <= zhi:  # the column's runs of one z image: contiguous in xs
                            iz = image[2, z + 2]
                            zend = min(zhi, -1) if iz < 0 else (min(zhi, shape[2] - 1) if iz == 0 else zhi)
                            ba = (E0 * shape[1] + E1) * shape[2] + wrapped[2, z + 2]
                            bz = (E0 * shape[1] + E1) * shape[2] + wrapped[2, zend + 2]
                            code = (i0 + 1) * 9 + (i1 + 1) * 3 + iz + 1
                            base = 0 if code == 13 else n + first[ba * 27 + code] - start[ba]
                            s0, s1, s2 = i0 * length[0], i1 * length[1], iz * length[2]
                            for s in range(start[ba], start[bz + 1]):
                                bx[m], by[m], bz_[m], bs[m] = xs[s, 0] + s0, xs[s, 1] + s1, xs[s, 2] + s2, s + base
                                m += 1
                            z = zend + 1
                    own = start[b + 1] - start[b]
                    if k + m * own > cap:
                        return rowptr, nbr, False
                    for a in range(own):
                        p = start[b] + a
                        rowptr[p] = k
                        x0, x1, x2 = xs[p, 0], xs[p, 1], xs[p, 2]
                        for j in range(a + 1, m):
                            d0, d1, d2 = x0 - bx[j], x1 - by[j], x2 - bz_[j]
                            nbr[k] = bs[j]
                            k += (d0 * d0 + d1 * d1 + d2 * d2) < cut2  # branch-free append
        rowptr[n] = k
        return rowptr, nbr[:k], True


# the half stencil as columns of bins along z, (o0, o1): the home column (the home bin and the two
# above it) first, then the 12 columns of five bins (z - 2 .. z + 2) of the _HALF offsets
_COLUMNS = np.array([(0, 0), (0, 1), (0, 2)] + [(i, j) for i in (1, 2) for j in range(-2, 3)], np.int64)


class ImageList:
    """The half list of a fully periodic box with its pairs' images fixed at the build (3D,
    numba, >= 5 bins of >= cutoff/2 per axis: `ImageList.fits`).

    order (N,): atom ids in bin order; rowptr (N+1,), nbr (P,) int32: row p holds the partners
    of atom order[p], entries s < N bin-order atoms, s >= N ghosts; ghost_src (G,) their
    bin-order atoms, ghost_shift (G, 3) their displacement, length; unwrap (N, 3): what the
    build subtracted from each atom (in bin order) to fold it into the box. The positions a
    force loop reads are then xe[p] = x[order[p]] - unwrap[p], xe[N + g] = xe[ghost_src[g]] +
    ghost_shift[g] (md.kernels.lj_images), valid until the list's own rebuild rule says a pair
    may have closed the skin.
    """

    # bins a hair wider than half the cutoff: an atom a rounding error outside its bin (below)
    # still has all its partners within the stencil's two bins
    BIN = 0.5 * (1.0 + 1e-12)

    @staticmethod
    def fits(cutoff, length) -> bool:
        return HAVE_NUMBA and bool(np.all(np.floor(np.asarray(length, float) / (ImageList.BIN * cutoff)) >= 5))

    _keys: dict = {}  # bin grid shape -> _ghost_keys

    def __init__(self, x, cutoff, length):
        length = np.asarray(length, float)
        x = np.ascontiguousarray(x, float)
        xw = _fold_all(x, length)
        bins = Bins(xw, self.BIN * cutoff, np.zeros(3), length, np.ones(3, bool))
        self.n, self.order = len(xw), bins.order
        xs, self.unwrap = _to_bins(x, xw, bins.ijk, bins.size, length, bins.order)
        buf = int(np.diff(bins.start).max()) * (len(_HALF) + 1) + 1
        expect = 2.0 * np.pi / 3.0 * cutoff ** 3 * self.n / float(np.prod(length))
        cap = int(self.n * (1.3 * expect + 8)) + buf
        shape = tuple(int(s) for s in bins.shape)
        if shape not in self._keys:
            self._keys[shape] = _ghost_keys(bins.shape, _HALF)
        first, self.ghost_src, self.ghost_shift = _ghosts(self._keys[shape], int(np.prod(shape)), bins.start, length)
        while True:
            self.rowptr, self.nbr, ok = _half_list_images(xs, bins.shape, bins.start, length, float(cutoff) ** 2,
                                                          _COLUMNS, first, cap, buf)
            if ok:
                break
            cap *= 2
