"""The layer contracts of .importlinter (import-linter): the judges import no engine and no adapter,
the shared theory imports neither side. `make test` runs pytest only, so the contracts run here."""
from __future__ import annotations

import configparser
import os
import pkgutil
import subprocess
import sys
from pathlib import Path

from partival import reference
ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")
# what a judge may import of reference: the scene, the trajectory, the shared theory
ALLOWED = {"schema", "scene", "effects", "trajectory", "theory", "jitlock"}  # jitlock: partival.reference imports it


def _lint(config: Path):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([str(LINT), "--config", str(config), "--no-cache"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)


def _contracts(path=ROOT / ".importlinter"):
    cp = configparser.ConfigParser()
    cp.read(path)
    return cp


def test_import_contracts_are_kept():
    out = _lint(ROOT / ".importlinter")
    assert out.returncode == 0, f"import-linter contracts broken (.importlinter):\n{out.stdout}{out.stderr}"
    assert "2 kept, 0 broken" in out.stdout, out.stdout


def test_every_engine_module_is_forbidden_to_the_judges():
    """A new reference.<method> must join the forbidden list, or the contract would miss it."""
    cp = _contracts()
    forbidden = set(cp["importlinter:contract:judges"]["forbidden_modules"].split())
    modules = {f"partival.reference.{m.name}" for m in pkgutil.iter_modules(reference.__path__)}
    missing = sorted(m for m in modules if m.rpartition(".")[2] not in ALLOWED and m not in forbidden)
    assert not missing, f"reference modules neither allowed to the judges nor forbidden: {missing}"
    assert "partival.validate.adapters" in forbidden


def test_a_broken_contract_fails_with_its_message(tmp_path):
    """The same contract over partival.validate.runner (which runs the adapters) is broken, and the output
    names the contract and the import chain: what a judge importing an engine would see."""
    cp = _contracts()
    cp["importlinter:contract:judges"]["source_modules"] = "partival.validate.runner"
    del cp["importlinter:contract:theory"]
    cfg = tmp_path / "contracts.ini"
    with open(cfg, "w") as fh:
        cp.write(fh)
    out = _lint(cfg)
    assert out.returncode != 0
    assert "BROKEN" in out.stdout and "partival.validate.runner is not allowed to import" in out.stdout, out.stdout
