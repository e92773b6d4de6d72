"""Every method is complete (in the spirit of LAMMPS's check_tests.py): the reference module
defines simulate, preflight and resources; it has observables of its own, a docs page, a test
module and at least one case. That every registered model is built by a case or a test is
checked at the end of the full run (tests/conftest.py)."""
import importlib
from pathlib import Path

import pytest

import shipped
from partival.reference import effects as fx
from partival.validate import cases
from partival.validate.observables import OBSERVABLES

ROOT = Path(__file__).resolve().parent.parent
fx.load_all()
METHODS = sorted(fx.METHODS)


@pytest.mark.parametrize("method", METHODS)
def test_method_is_complete(method):
    mod = importlib.import_module(f"partival.reference.{method}")
    missing = [f for f in ("simulate", "preflight", "resources") if not callable(getattr(mod, f, None))]
    assert not missing, f"partival.reference.{method} lacks {missing}"
    OBSERVABLES.load()
    assert any(k.startswith(f"{method}:") for k in OBSERVABLES), f"{method} has no observables of its own"
    assert (ROOT / "docs" / f"{method}.md").exists(), f"docs/{method}.md is missing"
    testing = [p.name for p in (ROOT / "tests").glob("test_*.py")
               if f"partival.reference.{method}" in p.read_text() or f"from partival.reference import {method}" in p.read_text()]
    assert testing, f"no test module imports partival.reference.{method}"
    assert any(cid.startswith(f"{method}.") for cid in cases.discover()), f"no case of {method}"


@pytest.mark.parametrize("cid", sorted(cases.discover()))
def test_every_case_estimates_its_resources(cid):
    """resources() answers from the scene keys alone, for the case and its quick mode."""
    from partival.validate.adapters.reference import resources
    for quick in (False, True):
        s = shipped.load(cid, quick=quick)
        r = resources(s)
        assert r is not None and r.bytes > 0 and r.steps >= 0 and r.keys, (cid, r)
