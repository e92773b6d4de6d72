"""Run one (case, engine): pre-flight, the engine, observables, checks -> one result row."""
from __future__ import annotations

import copy
import json
import time
import traceback

from partival.reference.preflight import check_resources, check_study, enforce
from partival.reference.scene import thaw
from partival.reference.schema import SceneError
from partival.reference.trajectory import Diverged, check_finite
from . import adapters
from .adapters.child import EngineError
from .adapters.reference import audit, preflight, resources
from .analytic import VALUES
from .checks import evaluate
from .execute import rebuild
from .observables import Unmeasurable, contract, observe


_VETTED: dict = {}


def vet(scene, unsafe: bool = False) -> list[str]:
    """Resources and pre-flight: SceneError when the scene is refused (the stability limits
    unless unsafe); returns the pre-flight's warnings. Remembered per scene, so that a command
    can vet every run it plans before the first starts without paying for pre-flight twice.
    The scene's deprecation notes (an old key the loader renamed) come first."""
    key = (scene.path, json.dumps(thaw(scene.raw), sort_keys=True, default=str), unsafe)
    if key not in _VETTED:
        check_resources(scene, resources(scene))
        if len(_VETTED) > 256:
            _VETTED.clear()
        _VETTED[key] = enforce(scene, preflight(scene), unsafe)
    return list(scene.renamed) + list(_VETTED[key])


def vet_all(scenes, unsafe: bool = False):
    """vet() every scene a command will run, before any of them runs."""
    for s in scenes:
        vet(s, unsafe)


def refusals(work, unsafe: bool = False) -> list[dict]:
    """The bad-input rows of a command's planned (scene, engine) runs, found before any runs:
    vet() of every override set case_plan would run (each check's `set`, or the scene itself).
    A dict in `work` is a row already refused (a file that did not load)."""
    rows = []
    for w in work:
        if isinstance(w, dict):
            rows.append(w)
            continue
        scene, engine = w
        try:
            vet_all([scene.override(json.loads(k)) for k in groups_of(scene, engine) or [json.dumps({})]], unsafe)
        except SceneError as e:
            rows.append(dict(case=scene.id, engine=engine, status="error", checks=[], metrics={}, wall_s=0.0,
                             notes=[], error=str(e), reason=str(e), bad_input=True))
    return rows


def vet_study(path, keys, runs, what: str) -> float:
    """The study's total work before its first run: runs [(scene, how many times)] estimated by
    the method's resources() (partival.reference.preflight.check_study); SceneError naming keys[0] above
    the study budget. Returns the estimated steps."""
    return check_study(path, keys, [(resources(s), n) for s, n in runs], what)


def simulate(scene, engine: str, unsafe: bool = False, fresh: bool = False):
    """vet() the scene, then the engine -> Trajectory (notes: the pre-flight warnings first).
    fresh: always run the engine (a timed run), never a kept trajectory. Every engine's
    trajectory is checked: finite (a NaN or infinity anywhere is Diverged at its sample),
    the method's trajectory contract (partival.validate.observables.contract: ContractError naming the
    field and the rule) and the method's audit (Diverged: e.g. a DEM run that gained energy)."""
    notes = vet(scene, unsafe)
    traj = adapters.get(engine).run(scene) if fresh else trajectory(scene, engine)
    check_finite(traj, scene.time.get("dt"), f"engine {engine!r}")
    contract.check(scene, traj)
    audit(scene, traj)
    traj.meta.setdefault("notes", [])
    traj.meta["notes"] = notes + list(traj.meta["notes"])
    return traj


def trajectory(scene, engine: str = "reference"):
    """The engine's run of the scene, without pre-flight: a kept one when the report keeps
    trajectories (PARTIVAL_TRAJECTORIES, keyed by content: partival.validate.cache) and this exact run
    was made before, else a new run, then kept. Artifacts call this to reuse the checks' runs."""
    from . import cache
    if cache.trajectory_dir() is None:
        return adapters.get(engine).run(scene)
    key = cache.trajectory_key(scene, engine)
    traj = cache.load_trajectory(key)
    if traj is None:
        traj = adapters.get(engine).run(scene)
        cache.save_trajectory(key, traj)
    return copy.deepcopy(traj)


class Runs:
    """The other engines' runs a scene's checks compare with, each run once: `against` (a
    two-run observable's partner, with its `against_set`) and `expected = "engine:<name>"`."""

    def __init__(self, scene, unsafe=False):
        self.scene, self.unsafe, self.done = scene, unsafe, {}

    def get(self, engine: str, sets=None):
        key = (engine, json.dumps(thaw(sets or {}), sort_keys=True))
        if key not in self.done:
            self.done[key] = simulate(self.scene.override(dict(sets or {})), engine, self.unsafe)
        return self.done[key]

    def partner(self, spec):
        """The run `spec` (a check or study table) compares with, or None."""
        return self.get(spec["against"], spec["against_set"]) if spec.get("against") else None


def compared_with(spec) -> set:
    """The engines a check or study table compares with (against, expected = "engine:<name>")."""
    ref = spec.get("expected")
    out = {ref.partition(":")[2]} if isinstance(ref, str) and ref.startswith("engine:") else set()
    return out | ({spec["against"]} if spec.get("against") else set())


def compares_itself(spec, engine: str) -> bool:
    """Whether a check compares the engine's run with the same run: it says nothing there and
    applies to the other engines. Against the engine's own run under other settings
    (`against_set`, e.g. the beam's dynamics against its direct solve) it is a comparison."""
    ref = spec.get("expected")
    if isinstance(ref, str) and ref == f"engine:{engine}":
        return True
    return spec.get("against") == engine and not spec.get("against_set")


def unsupported(scene, spec) -> str | None:
    """Why the engines a table compares with cannot run the scene (None when they can)."""
    others = []
    if spec.get("against"):
        others.append((spec["against"], scene.override(dict(spec["against_set"]))))
    ref = spec.get("expected")
    if isinstance(ref, str) and ref.startswith("engine:"):
        others.append((ref.partition(":")[2], scene))
    for engine, s in others:
        reason = adapters.get(engine).supports(s)
        if reason:
            what = spec.get("label") or spec.get("quantity") or spec.get("criterion")
            return f"{what} compares with engine {engine!r}, which is n/a here: {reason}"
    return None


def reference_value(ref, scene, quantity, runs: Runs | None = None, spec=None):
    """Resolve an expected value: a number, 'analytic:<name>' or 'engine:<name>'."""
    if not isinstance(ref, str):
        return float(ref)
    kind, _, name = ref.partition(":")
    if kind == "analytic":
        return float(VALUES.get_fn(name)(scene))
    runs = runs or Runs(scene)
    other = runs.get(name)
    return observe(quantity, other, scene, runs.partner(spec) if spec else None)


def groups_of(scene, engine: str) -> dict[str, list]:
    """The checks that apply to the engine, grouped by their override set (canonical JSON)."""
    groups: dict[str, list] = {}
    for e in scene.expect:
        if (e["engines"] is None or engine in e["engines"]) and not compares_itself(e, engine):
            groups.setdefault(json.dumps(thaw(e["set"]), sort_keys=True), []).append(e)
    return groups


def error_fields(e: BaseException, engine: str) -> dict:
    """The row fields of a run that raised `e` (status error, and why)."""
    if isinstance(e, SceneError):
        return dict(status="error", error=str(e), bad_input=True)
    if isinstance(e, Diverged):
        return dict(status="error", error=str(e), diverged=dict(step=e.step, time=e.time, reason=e.reason))
    if isinstance(e, EngineError):
        return dict(status="error", error=f"{engine}: {e}")
    if isinstance(e, Unmeasurable):
        return dict(status="error", error=f"unmeasurable: {e}")
    if isinstance(e, contract.ContractError):
        return dict(status="error", error=f"{engine}: {e}", contract=dict(field=e.field, rule=e.rule))
    tb = getattr(e, "remote_traceback", "") or traceback.format_exc(limit=4)
    return dict(status="error", error=f"{type(e).__name__}: {e}", traceback=tb)


def metric_key(metrics: dict, label: str) -> str:
    """The label, or "label [2]", "label [3]"... where checks share a label (the default one, the
    quantity: a later check's value overwrote an earlier one's)."""
    key, n = label, 1
    while key in metrics:
        n += 1
        key = f"{label} [{n}]"
    return key


def run_group(s, engine: str, specs, unsafe: bool = False) -> dict:
    """One (case, engine, override set) run and the checks that read it: {checks, metrics,
    notes} and, when it raised, the error fields (what was measured before is kept)."""
    out = dict(checks=[], metrics={}, notes=[])
    try:
        traj = simulate(s, engine, unsafe)
        runs = Runs(s, unsafe)
        out["notes"] = list(traj.meta.get("notes", []))
        for m in ("steps", "setup_s", "run_s"):
            if m in traj.meta:
                out["metrics"][m] = traj.meta[m]
        for spec in specs:
            observed = observe(spec["quantity"], traj, s, runs.partner(spec))
            expected = None if spec["expected"] is None else reference_value(
                spec["expected"], s, spec["quantity"], runs, spec)
            check = evaluate(spec, observed, expected)
            out["checks"].append(check)
            out["metrics"][metric_key(out["metrics"], spec["label"])] = check["observed"]
    except Exception as e:  # the row says what went wrong; the store keeps only what repeats
        out["failed"] = error_fields(e, engine)
        out["transient"] = not isinstance(e, (SceneError, Diverged, Unmeasurable, contract.ContractError))
    return out


def case_plan(scene, engine: str, unsafe: bool = False, key=None):
    """The plan (partival.validate.execute) of `partival run` for one (case, engine): vets every override
    set here, runs each as a task (run_group), and merges them in order into one row, exactly
    as a run one after another: the first error ends the row. key(s, engine, specs) -> the
    task's content key (None: not stored)."""
    from .execute import Task, kernel_group
    row = dict(case=scene.id, engine=engine, status="pass", checks=[], metrics={}, wall_s=0.0,
               notes=[], error=None)
    t0 = time.perf_counter()
    try:
        reason = adapters.refusal(engine, scene)
        groups = groups_of(scene, engine)
        if not reason and scene.expect and not groups:
            reason = (f"none of the case's {len(scene.expect)} checks applies to engine {engine!r} "
                      "(each names its engines)")
        if not reason:
            reason = next(filter(None, (unsupported(scene.override(json.loads(k)), e)
                                        for k, specs in groups.items() for e in specs)), None)
        if reason:
            for k in groups:  # bad input is reported before an n/a judge
                vet(scene.override(json.loads(k)), unsafe)
            row.update(status="n/a", error=reason)
            return row
        if not groups:  # a case without checks still runs: its metrics are the result
            groups[json.dumps({})] = []
            row["notes"].append("the case declares no checks ([[expect]]): the run's metrics are its "
                                "result, nothing was compared")
        scenes = [scene.override(json.loads(k)) for k in groups]
        vet_all(scenes, unsafe)
        tasks = [Task(run_group, (s, engine, [thaw(e) for e in specs], unsafe),
                      key=key(s, engine, specs) if key else None,
                      label=f"{scene.id} [{engine}] run {k}", group=kernel_group(engine, scene))
                 for s, (k, specs) in zip(scenes, groups.items())]
        setup = time.perf_counter() - t0
        results = yield tasks
        row["wall_s"] = setup + sum(r.get("wall_s") or 0.0 for r in results)
        provenance(row, results)
        for r in results:
            if not r["ok"]:  # the task itself failed (killed, its worker died)
                raise rebuild(r["error"])
            part = r["value"]
            row["notes"] += [n for n in part["notes"] if n not in row["notes"]]
            for m in ("steps", "setup_s", "run_s"):
                if m in part["metrics"]:
                    row["metrics"][m] = row["metrics"].get(m, 0) + part["metrics"][m]
            for c in part["checks"]:  # a check's non-finite values, named in the row (README)
                bad = [f"checks.{len(row['checks'])}.{x}" for x in c.get("nonfinite", ())]
                bad += [f"metrics.{c['quantity']}: {x.partition(': ')[2]}" for x in c.get("nonfinite", ())
                        if x.startswith("observed:")]
                if bad:
                    row["nonfinite"] = row.get("nonfinite", []) + bad
                row["checks"].append(c)
            for k, v in part["metrics"].items():
                if k not in ("steps", "setup_s", "run_s"):
                    row["metrics"][metric_key(row["metrics"], k)] = v
            if "failed" in part:
                row.update(part["failed"])
                return row
        if not all(c["passed"] for c in row["checks"]):
            row["status"] = "fail"
    except Exception as e:  # one failing case never stops the others
        row.update(error_fields(e, engine))
    finally:
        if not row["wall_s"]:
            row["wall_s"] = time.perf_counter() - t0
        row["reason"] = row["error"]  # the key every row kind uses; `error` kept for old readers
    return row


def provenance(row, results):
    """Whether a row's tasks ran now or came from the store, and from which revision."""
    done = [r for r in results if "reused" in r]
    if not done:
        return
    reused = [r for r in done if r["reused"]]
    row["reused"] = bool(results) and len(reused) == len(results)
    revs = sorted({r["revision"] for r in done})
    row["revision"] = revs[0] if len(revs) == 1 else revs
    row["computed_at"] = min(r["computed_at"] for r in done)


def run_case(scene, engine: str, unsafe: bool = False) -> dict:
    """The JSON row of `partival run`: case, engine, status, checks, metrics, wall_s (+ notes),
    run here, one override set after another."""
    from .execute import Inline, drive
    return drive([case_plan(scene, engine, unsafe)], Inline())[0].get()
