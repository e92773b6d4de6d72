"""Convergence studies: sweep one parameter, fit the observed order by log-log least squares."""
from __future__ import annotations

import numpy as np

from partival.reference.scene import thaw
from . import adapters
from .execute import Inline, Task, drive, kernel_group, value
from .observables import observe
from .runner import Runs, compared_with, provenance, simulate, unsupported, vet_all, vet_study


def fit_order(values, errors) -> tuple[float, list[float]]:
    """Least-squares slope of log(error) against log(value) over the valid points (value and
    error finite and > 0), and the pairwise slopes; the slope is NaN (null in the JSON, named
    under nonfinite) with fewer than two distinct valid values: a line through one point is
    no order."""
    v, e = np.asarray(values, float), np.asarray(errors, float)
    ok = np.isfinite(v) & np.isfinite(e) & (v > 0) & (e > 0)
    with np.errstate(all="ignore"):
        lv, le = np.log(v), np.log(e)
        pairwise = [float(x) for x in np.diff(le) / np.diff(lv)]
    if len(set(v[ok])) < 2:
        return float("nan"), pairwise
    return float(np.polyfit(lv[ok], le[ok], 1)[0]), pairwise


def level_error(s, engine: str, study, unsafe: bool = False) -> float:
    """One level of a study (a task): the engine's run at this parameter value, judged."""
    other = Runs(s, unsafe).partner(study)
    return observe(study["quantity"], simulate(s, engine, unsafe), s, other)


def converge(scene, engine: str = "reference", unsafe: bool = False) -> list[dict]:
    """One row per [[convergence]] study: parameter, values, errors, observed_order,
    pairwise_orders, expected_order, passed (|p - p_expected| <= tolerance and the finest
    error <= max_error). Runs here, one level after another."""
    return drive([converge_plan(scene, engine, unsafe)], Inline())[0].get()


def converge_plan(scene, engine: str = "reference", unsafe: bool = False, key=None):
    """The plan (partival.validate.execute) of converge(): every level of every study is one task."""
    rows, planned = [], []
    for i, study in enumerate(scene.convergence):
        name = study["name"] or study["quantity"]
        base = scene.override(dict(study["set"]))
        reason = adapters.refusal(engine, base) or unsupported(base, study)
        if reason:
            rows.append(dict(case=scene.id, engine=engine, name=name, status="n/a", reason=reason))
            continue
        scenes = [base.override({study["parameter"]: v}) for v in study["values"]]
        vet_all(scenes, unsafe)  # every level refused or accepted before the first runs
        judged = [s.override(dict(study["against_set"])) for s in scenes] if study.get("against") else []
        vet_study(scene.path, [f"convergence.{i}.values"], [(s, 1) for s in scenes + judged],
                  f"{len(scenes)} levels" + (" and their judges' runs" if judged else ""))
        spec = thaw(study)
        tasks = [Task(level_error, (s, engine, spec, unsafe), label=f"{scene.id} [{engine}] {name} {v:g}",
                      group=kernel_group(engine, scene),
                      key=key("convergence", s, [engine, *sorted(compared_with(study))], spec,
                              engine=engine, unsafe=unsafe) if key else None)
                 for s, v in zip(scenes, study["values"])]
        rows.append(None)
        planned.append((len(rows) - 1, study, tasks))
    results = yield [t for _, _, ts in planned for t in ts]
    k = 0
    for i, study, tasks in planned:
        got = results[k:k + len(tasks)]
        k += len(tasks)
        rows[i] = _row(scene, engine, study, [value(r) for r in got])
        provenance(rows[i], got)
    return rows


def _row(scene, engine, study, errors) -> dict:
    p, pairwise = fit_order(study["values"], errors)
    # the finest point: smallest parameter for a positive order (dt, h), largest for a
    # negative one (rows, particles per length)
    pick = np.argmin if study["expected_order"] > 0 else np.argmax
    finest = errors[int(pick(np.asarray(study["values"])))]
    row = dict(case=scene.id, engine=engine, name=study["name"] or study["quantity"],
               parameter=study["parameter"], values=list(study["values"]), errors=errors,
               quantity=study["quantity"], observed_order=p, pairwise_orders=pairwise,
               expected_order=study["expected_order"], tolerance=study["tolerance"],
               finest_error=finest, max_error=study["max_error"],
               passed=bool(np.isfinite(p) and np.all(np.isfinite(errors))
                           and abs(p - study["expected_order"]) <= study["tolerance"]
                           and finest <= study["max_error"]))
    if not np.isfinite(p):
        row["reason"] = "no observed order: fewer than two levels with a finite error > 0"
    elif not np.all(np.isfinite(errors)):
        row["reason"] = "a level's error is not finite (a NaN is a divergence)"
    return row
