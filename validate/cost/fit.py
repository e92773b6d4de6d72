"""Fits of one route's measured points: the cost exponent, the floor, the answer for a tolerance.

Pure functions of the point rows (dicts with value, error, wall_s, memory_bytes), so that the
logic is tested on constructed rows. Points are taken coarse to fine (the route's value order).

- Deterministic routes: the error falls as a power of the cost until, possibly, a floor. The
  route is SATURATED when its finest point is no better than 0.8 x the best coarser one
  (refinement stopped paying); its floor is then the lowest measured error. The cost exponent p
  of time ~ error^-p is the least-squares slope of log(time) against log(error) over the points
  that still improved on the ones before (at least two, else p is undefined).
- Statistical routes (a number of steps or samples x): error^2 = A + B / x, fitted by least
  squares; the floor is sqrt(A) (the systematic error that no amount of averaging removes), p
  2 x the slope of log(time) against log(x) (the model's noise part falls as x^-1/2), undefined
  when averaging did not pay (B <= 0).

For a tolerance: a measured point at or below it answers (the cheapest such, not extrapolated);
else a saturated route, or a tolerance at or below a statistical floor, is not reachable; else
the fit extrapolates from the finest point, t = t_f (e_f / tol)^p (memory and the parameter
alike), marked extrapolated, and refused when the predicted memory exceeds the budget.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

IMPROVES = 0.8  # a refinement must cut the error by 20 % to count as still converging


@dataclass
class RouteFit:
    points: list = field(default_factory=list)
    kind: str = "deterministic"
    p: float | None = None          # time ~ error^-p
    m: float | None = None          # memory ~ error^-m
    s: float | None = None          # parameter ~ error^s
    saturated: bool = False
    floor: float | None = None
    improving: list = field(default_factory=list)  # indices of the points the fit rests on
    a: float | None = None          # statistical: error^2 = a + b / x
    b: float | None = None


def _slope(x, y):
    """Least-squares slope of log y against log x (None below two distinct points)."""
    x, y = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    if len(x) < 2 or np.ptp(x) == 0:
        return None
    return float(np.polyfit(x, y, 1)[0])


def ordered(points, values=()):
    """Points coarse to fine: by the route's value order, unknown values by their wall time."""
    order = {v: i for i, v in enumerate(values)}
    return sorted(points, key=lambda r: (order.get(r["value"], len(order)), r["wall_s"]))


def improving(errors) -> list[int]:
    """Indices of the points each better than IMPROVES x every point before it."""
    out, best = [], math.inf
    for i, e in enumerate(errors):
        if e < IMPROVES * best:
            out.append(i)
        best = min(best, e)
    return out


def fit(points, kind="deterministic", values=()) -> RouteFit:
    pts = [p for p in ordered(points, values) if p.get("error") is not None and p["error"] > 0
           and p.get("wall_s")]
    f = RouteFit(points=pts, kind=kind)
    if not pts:
        return f
    e = np.array([p["error"] for p in pts])
    if kind == "statistical":
        _statistical(f, pts, e)
    else:
        f.improving = improving(e)
        f.saturated = bool(len(pts) >= 2 and e[-1] >= IMPROVES * e[:-1].min())
        f.floor = float(e.min()) if f.saturated else None
    if kind == "statistical":
        _statistical_exponents(f, pts)
        return f
    use = [pts[i] for i in f.improving]
    if len(use) >= 2:
        err = [p["error"] for p in use]
        t = _slope(err, [p["wall_s"] for p in use])
        f.p = None if t is None else -t
        mem = [p.get("memory_bytes") for p in use]
        if all(m for m in mem):
            mm = _slope(err, mem)
            f.m = None if mm is None else -mm
        if all(isinstance(p["value"], (int, float)) and p["value"] > 0 for p in use):
            f.s = _slope(err, [p["value"] for p in use])
    return f


def _statistical_exponents(f, pts):
    """The noise part falls as x^-1/2 by the model, so time ~ x^bt gives p = 2 bt (bt, and the
    memory's and the parameter's exponents, fitted over every point); undefined when averaging
    did not pay (no noise term)."""
    if f.b is None or f.b <= 0:
        return
    x = [float(p["value"]) for p in pts]
    bt = _slope(x, [p["wall_s"] for p in pts])
    f.p = None if bt is None else 2 * bt
    mem = [p.get("memory_bytes") for p in pts]
    bm = _slope(x, mem) if all(mem) else None
    f.m = None if bm is None else 2 * bm
    f.s = -2.0


def _statistical(f, pts, e):
    """error^2 = a + b / x by least squares on (1/x, error^2)."""
    x = np.array([float(p["value"]) for p in pts])
    if len(pts) >= 2 and np.ptp(x) > 0:
        X = np.stack([np.ones_like(x), 1 / x], 1)
        (a, b), *_ = np.linalg.lstsq(X, e**2, rcond=None)
        f.a, f.b = float(a), float(b)
    if f.b is None or f.b <= 0:  # averaging did not pay at all: the floor is what was measured
        f.saturated, f.floor = len(pts) >= 2, float(e.min())
        f.improving = improving(e) if len(pts) >= 2 and e[-1] < IMPROVES * e[:-1].min() else []
        return
    f.floor = math.sqrt(f.a) if f.a > 0 else None  # a <= 0: no floor resolved by these points
    f.saturated = bool(f.a > 0)
    f.improving = [i for i in range(len(pts)) if e[i] ** 2 > 2 * max(f.a, 0.0)]


def answer(f: RouteFit, tol: float, budget: float | None = None) -> dict:
    """How the route meets `tol`: status reached | extrapolated | not reachable, the point (or the
    prediction) with value, error, wall_s, memory_bytes, and why when not reachable."""
    if not f.points:
        return dict(status="not measured", reached=False, extrapolated=False)
    hit = [p for p in f.points if p["error"] <= tol]
    if hit:
        p = min(hit, key=lambda r: r["wall_s"])
        return dict(status="reached", reached=True, extrapolated=False, value=p["value"], error=p["error"],
                    wall_s=p["wall_s"], memory_bytes=p.get("memory_bytes"))
    best = min(f.points, key=lambda r: r["error"])
    floor = dict(status="not reachable", reached=False, extrapolated=False, value=best["value"],
                 error=best["error"], wall_s=best["wall_s"], memory_bytes=best.get("memory_bytes"))
    if f.kind == "statistical" and f.floor is not None and tol <= f.floor:
        return dict(floor, reason=f"at or below the statistical route's floor {f.floor:.3g} (error^2 = "
                    f"floor^2 + noise / {'x' if f.b is None else 'parameter'})")
    if f.saturated and f.kind != "statistical":
        return dict(floor, reason=f"saturated: refinement stopped paying at error {f.floor:.3g}")
    if f.kind == "statistical" and f.b is not None and f.b > 0:
        return _extrapolate_statistical(f, tol, floor, budget)
    if f.p is None:
        return dict(floor, reason="too few converging points to extrapolate")
    last = f.points[f.improving[-1]] if f.improving else f.points[-1]
    ratio = last["error"] / tol
    out = dict(status="extrapolated", reached=False, extrapolated=True, error=tol,
               wall_s=last["wall_s"] * ratio ** f.p,
               memory_bytes=None if f.m is None or not last.get("memory_bytes")
               else last["memory_bytes"] * ratio ** max(f.m, 0.0),
               value=None if f.s is None else last["value"] * (tol / last["error"]) ** f.s,
               from_value=last["value"])
    return _budget(out, budget)


def _extrapolate_statistical(f, tol, floor, budget):
    x = f.b / (tol**2 - max(f.a, 0.0))
    pts = f.points
    xs = [float(p["value"]) for p in pts]
    last = pts[-1]
    bt = _slope(xs, [p["wall_s"] for p in pts]) or 1.0
    mem = [p.get("memory_bytes") for p in pts]
    bm = _slope(xs, mem) if all(mem) else None
    grow = x / float(last["value"])
    out = dict(status="extrapolated", reached=False, extrapolated=True, error=tol, value=x,
               wall_s=last["wall_s"] * grow ** bt, from_value=last["value"],
               memory_bytes=None if bm is None else last["memory_bytes"] * grow ** max(bm, 0.0))
    return _budget(out, budget)


def _budget(out, budget):
    if budget and out.get("memory_bytes") and out["memory_bytes"] > budget:
        return dict(out, status="not reachable",
                    reason=f"the predicted memory {out['memory_bytes']:.3g} B exceeds the budget {budget:.3g} B")
    return out
