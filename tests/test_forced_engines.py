"""Every engine forced on every case (`partival run CASE --engine E`): the answer is a pass, or
n/a with the reason - never a run of something the engine cannot express, never a crash.
Combinations a case names itself are run by tests/test_cases.py."""
import os

import pytest

import shipped
from partival.validate import adapters, cases
from partival.validate.runner import run_case

adapters.ENGINES.load()
# lbmpy generates and compiles C for every scene (20-120 s a case here): its forced runs are
# measured by `PARTIVAL_SLOW=1 pytest tests/test_forced_engines.py` (all pass, 2026-12-17). OpenMM's
# Reference platform steps 5-10x slower than the reference (~5 min for the md cases' short modes,
# where its one miss is chance: docs/openmm.md); tests/test_openmm.py checks it in 5 s
SLOW = {"lbmpy": "compiles every scene", "openmm": "steps slowly on its Reference platform (docs/openmm.md)"}
OWN = {cid: shipped.load(cid).engines for cid in shipped.IDS}  # once a process: tests/shipped.py
COMBOS = [(cid, e) for cid in OWN for e in sorted(adapters.ENGINES) if e not in OWN[cid]]


@pytest.mark.parametrize("cid,engine", COMBOS, ids=[f"{c}-{e}" for c, e in COMBOS])
def test_forced_engine_passes_or_says_why_not(cid, engine):
    scene = shipped.load(cid, quick=True)
    reason = adapters.get(engine).supports(scene)
    if reason:
        assert isinstance(reason, str) and len(reason) > 10, reason
        return
    if engine in SLOW and not os.environ.get("PARTIVAL_SLOW"):
        pytest.skip(f"{engine} {SLOW[engine]}; run with PARTIVAL_SLOW=1")
    row = run_case(scene, engine)
    assert row["status"] in ("pass", "n/a"), (cid, engine, row["error"], row["checks"])
    if row["status"] == "n/a":
        assert row["error"], "an n/a result must say why"


def test_lbmpy_refuses_the_pressure_channel():
    """It has no Zou-He boundary in this translation (it used to die with ZeroDivisionError)."""
    reason = adapters.get("lbmpy").supports(cases.load("lbm.poiseuille_pressure", quick=True))
    assert reason and "pressure" in reason, reason


def test_lammps_refuses_the_beam_dynamics():
    """LAMMPS minimises the static problem: it must not answer a damped-dynamics scene."""
    reason = adapters.get("lammps").supports(cases.load("beam.dynamics", quick=True))
    assert reason and "dynamics" in reason, reason
