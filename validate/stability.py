"""Stability scans ("hard cases stay stable"): bisect the measured boundary, compare to theory."""
from __future__ import annotations

import math

from reference.trajectory import Diverged
from .adapters.reference import preflight
from .observables import observe
from .runner import reference_value, simulate


def theory_of(study, scene) -> float:
    if study["theory"] == "preflight":
        bounds = [lim.bound for lim in preflight(scene) if lim.key == study["parameter"] and lim.refuse]
        if not bounds:
            raise ValueError(f"{scene.path}: stability: no pre-flight limit on {study['parameter']}")
        return min(bounds)
    return reference_value(study["theory"], scene, None)


def probe(scene, study, value, engine) -> dict:
    """Run at parameter = value with pre-flight off; stable when the criterion stays <= threshold."""
    s = scene.override({study["parameter"]: value})
    try:
        metric = observe(study["criterion"], simulate(s, engine, unsafe=True), s)
        return dict(value=value, stable=bool(math.isfinite(metric) and metric <= study["threshold"]),
                    metric=metric, diverged=None)
    except Diverged as e:
        return dict(value=value, stable=False, metric=None, diverged=str(e))


def stability(scene, engine: str = "reference") -> list[dict]:
    """One row per [[stability]] study: measured boundary beside theory, and every probe."""
    rows = []
    for study in scene.stability:
        base = scene.override(dict(study["set"]))
        theory = theory_of(study, base)
        lo, hi = (b * theory for b in study["bracket"])
        probes = [probe(base, study, lo, engine), probe(base, study, hi, engine)]
        bracketed = probes[0]["stable"] and not probes[1]["stable"]
        while bracketed and (hi - lo) > study["rtol"] * theory:
            mid = 0.5 * (lo + hi)
            p = probe(base, study, mid, engine)
            probes.append(p)
            lo, hi = (mid, hi) if p["stable"] else (lo, mid)
        measured = 0.5 * (lo + hi) if bracketed else None
        rel = None if measured is None else measured / theory - 1.0
        rows.append(dict(case=scene.id, engine=engine, name=study["name"] or study["parameter"],
                         parameter=study["parameter"], theory=theory, measured=measured,
                         relative_difference=rel, tolerance=study["tolerance"],
                         stable_below=lo if bracketed else None, unstable_above=hi if bracketed else None,
                         bracketed=bracketed, criterion=study["criterion"], threshold=study["threshold"],
                         probes=sorted(probes, key=lambda p: p["value"]),
                         passed=bool(bracketed and abs(rel) <= study["tolerance"])))
    return rows
