"""Stability scans ("hard cases stay stable"): bisect the measured boundary, compare to theory."""
from __future__ import annotations

import math

import numpy as np

from partival.reference.schema import SceneError
from partival.reference.trajectory import Diverged
from . import adapters
from partival.reference.preflight import check_resources, study_budget, study_steps
from .adapters.reference import preflight, resources
from .observables import observe
from partival.reference.scene import thaw
from .execute import Inline, Task, drive, kernel_group, value
from .runner import Runs, compared_with, provenance, reference_value, simulate, unsupported, vet_study


def theory_of(study, scene, i=0) -> float:
    if study["theory"] == "preflight":
        bounds = [lim.bound for lim in preflight(scene) if lim.key == study["parameter"] and lim.refuse]
        if not bounds:
            raise SceneError(scene.path, f"stability.{i}.theory", "theory = 'preflight', but the "
                             f"pre-flight sets no limit on {study['parameter']} for this scene",
                             ("preflight", "analytic:<name>", "<number>"))
        return min(bounds)
    return reference_value(study["theory"], scene, study["criterion"])


def rtol_floor(bracket) -> float:
    """The smallest bisection resolution (relative to the theory) a float64 bracket can reach:
    8 units in the last place of its larger end, so that every midpoint lies strictly inside."""
    return 8.0 * float(np.finfo(float).eps) * max(abs(b) for b in bracket)


def probes_of(study) -> int:
    """Probes a bisection of the study takes at most: the two ends, then one midpoint per halving
    of the bracket until it is rtol wide."""
    b0, b1 = study["bracket"]
    return 2 + max(0, math.ceil(math.log2((b1 - b0) / study["rtol"])))


def probe(scene, study, value, engine) -> dict:
    """Run at parameter = value with pre-flight off; stable when the criterion stays <= threshold."""
    s = scene.override({study["parameter"]: value})
    try:
        traj = simulate(s, engine, unsafe=True)
        metric = observe(study["criterion"], traj, s, Runs(s, unsafe=True).partner(study))
        return dict(value=value, stable=bool(math.isfinite(metric) and metric <= study["threshold"]),
                    metric=metric, diverged=None)
    except Diverged as e:
        return dict(value=value, stable=False, metric=None, diverged=str(e))


def stability(scene, engine: str = "reference") -> list[dict]:
    """One row per [[stability]] study: measured boundary beside theory, and every probe.
    Runs here, one probe after another."""
    return drive([stability_plan(scene, engine)], Inline())[0].get()


def stability_engines(scene) -> list[str]:
    """The engines a report scans the case's stability studies on: the reference, whose scans
    the case's budget is sized for, and every engine the report adds with --engine (those of
    scene.engines beyond the case's own case.engines), as runs and convergence add them; each
    is n/a with the reason where adapters.refusal (the case's exclusion, supports()) says so."""
    own = (scene.raw.get("case") or {}).get("engines", ["reference"])
    return list(dict.fromkeys(["reference", *(e for e in scene.engines if e not in own)]))


def stability_plan(scene, engine: str = "reference", key=None):
    """The plan (partival.validate.execute) of stability(): the studies side by side, each a bisection
    whose probes are tasks (the bracket's two ends together, then one midpoint at a time)."""
    for i, study in enumerate(scene.stability):  # every study refused or accepted before the first probe
        _vet(scene, engine, i, study)
    outcomes = yield [_study_plan(scene, engine, i, study, key) for i, study in enumerate(scene.stability)]
    return [o.get() for o in outcomes]


def _vet(scene, engine, i, study):
    """Before any probe: the rtol a float64 bisection can reach, the resources of the bracket's
    ends (they bound what the bisection asks for) and the scan's total work (partival.validate.runner.
    vet_study: every probe as costly as the costlier end, with its judge's run), refused naming
    stability.<i>.rtol when the default rtol would fit, else the bracket."""
    floor = rtol_floor(study["bracket"])
    if not study["rtol"] >= floor:
        raise SceneError(scene.path, f"stability.{i}.rtol", f"{study['rtol']:.3g} is below what a bisection of "
                         f"the bracket {list(study['bracket'])} can resolve in float64: the smallest allowed "
                         f"rtol is {floor:.3g} (a few units in the last place of the bracket's larger end)")
    base = scene.override(dict(study["set"]))
    if adapters.refusal(engine, base) or unsupported(base, study):
        return
    theory = theory_of(study, base, i)
    ends = [base.override({study["parameter"]: b * theory}) for b in study["bracket"]]
    for k, (b, s) in enumerate(zip(study["bracket"], ends)):  # the ends bound what the bisection asks for
        try:
            check_resources(s, resources(s))
        except SceneError as e:  # name the keys the user set, not the derived parameter
            raise SceneError(scene.path, f"stability.{i}.bracket[{k}]", f"the scan's end {study['parameter']} = "
                             f"bracket[{k}] x theory = {b:g} x {theory:.6g} = {b * theory:.6g} (stability.{i}.theory = "
                             f"{study['theory']!r}) is refused: {e.key}: {e.message}") from None
    worst = max(ends, key=lambda s: study_steps([(resources(s), 1)]))
    runs = [worst] + ([worst.override(dict(study["against_set"]))] if study.get("against") else [])
    n, usual = probes_of(study), probes_of(dict(study, rtol=1e-3))  # 1e-3: the schema's default
    per = study_steps([(resources(s), 1) for s in runs])
    keys = [f"stability.{i}.rtol", f"stability.{i}.bracket"]
    if not (n > usual and usual * per <= study_budget()):
        keys.reverse()
    vet_study(scene.path, keys, [(s, n) for s in runs], f"{n} probes of up to {per:.3g} steps each "
              f"(rtol {study['rtol']:g})")


def _study_plan(scene, engine, i, study, key):
    name = study["name"] or study["parameter"]
    base = scene.override(dict(study["set"]))
    reason = adapters.refusal(engine, base) or unsupported(base, study)
    if reason:
        return dict(case=scene.id, engine=engine, name=name, status="n/a", reason=reason)
    theory = theory_of(study, base, i)
    lo, hi = (b * theory for b in study["bracket"])
    spec, done = thaw(study), []

    def task(v):
        s = base.override({study["parameter"]: v})
        return Task(probe, (base, spec, v, engine), label=f"{scene.id} [{engine}] {name} {v:.6g}",
                    group=kernel_group(engine, scene),
                    key=key("stability", s, [engine, *sorted(compared_with(study))], spec,
                            engine=engine, value=v) if key else None)

    got = yield [task(lo), task(hi)]
    done += got
    probes = [value(r) for r in got]
    bracketed = probes[0]["stable"] and not probes[1]["stable"]
    while bracketed and (hi - lo) > study["rtol"] * theory:
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:  # the ends are adjacent floats: nothing is left to bisect
            break
        got = yield [task(mid)]
        done += got
        p = value(got[0])
        probes.append(p)
        lo, hi = (mid, hi) if p["stable"] else (lo, mid)
    measured = 0.5 * (lo + hi) if bracketed else None
    rel = None if measured is None else measured / theory - 1.0
    row = dict(case=scene.id, engine=engine, name=name,
               parameter=study["parameter"], theory=theory, measured=measured,
               relative_difference=rel, tolerance=study["tolerance"],
               stable_below=lo if bracketed else None, unstable_above=hi if bracketed else None,
               bracketed=bracketed, criterion=study["criterion"], threshold=study["threshold"],
               probes=sorted(probes, key=lambda p: p["value"]),
               passed=bool(bracketed and abs(rel) <= study["tolerance"]))
    provenance(row, done)
    return row
