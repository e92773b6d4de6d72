import json
import os
import tempfile
from pathlib import Path

# Tests never write into the repository's results store.
os.environ.setdefault("PARTIVAL_STORE", tempfile.mkdtemp(prefix="partival-store-"))

# The threads of numba's prange kernels (GNU OpenMP: partival.reference.lbm.kernels picks the
# 'omp' layer; NUMBA_NUM_THREADS is the core count) wait for the next parallel region sleeping,
# not spinning. `make test` runs one worker a core and each kernel starts a thread a core: a
# spinning waiter holds the core the other worker (or the other thread of its own team) needs,
# and the many short regions of the 3D LBM stability probes took 10-20x longer
# (tests/test_cases.py -k lbm: 38 s against 22 s, one core free). The wait policy changes when a
# thread sleeps, not what any thread computes. Set before libgomp loads (it reads the environment
# once), here and in every child that inherits this environment; a value already set is kept.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

# --- model coverage (in the spirit of LAMMPS's unittest/force-styles/check_tests.py) ----------
# Every registered effect model must be BUILT by the suite: by a case (tests/test_cases.py runs
# them all) or by a test. The full run records each (method, effect, model) that
# partival.reference.effects.build_terms constructs and fails when a registered one never was. Under
# pytest-xdist (`make test` runs `-n auto`) each worker leaves its set in a folder that the workers
# inherit from the controller through the environment, and the controller joins them.
import pytest  # noqa: E402

from partival.reference import effects as _fx  # noqa: E402

BUILT: set = set()
_COVERAGE = os.environ.setdefault("PARTIVAL_COVERAGE_DIR", tempfile.mkdtemp(prefix="partival-coverage-"))
_build = _fx.build_terms


def _recording_build(scene, system):
    BUILT.update((scene.method, name, eff.model) for name, eff in scene.effects.items())
    return _build(scene, system)


_fx.build_terms = _recording_build


def _full_run(session) -> bool:
    opt = session.config.option
    args = [os.path.basename(os.path.normpath(a)) for a in session.config.args]
    return not opt.keyword and not opt.markexpr and args in ([], ["tests"]) and not session.testsfailed


def pytest_sessionfinish(session, exitstatus):
    worker = getattr(session.config, "workerinput", None)
    if worker is not None:  # an xdist worker: hand what it built to the controller
        Path(_COVERAGE, f"{worker['workerid']}.json").write_text(json.dumps(sorted(BUILT)))
        return
    if exitstatus != 0 or not _full_run(session):
        return
    built = set(BUILT)
    for f in Path(_COVERAGE).glob("*.json"):
        built |= {tuple(x) for x in json.loads(f.read_text())}
    _fx.load_all()
    registered = {(m, e, model) for (m, e), models in _fx.TERMS.items() for model in models}
    missing = sorted(registered - built)
    if missing:
        session.config.pluginmanager.get_plugin("terminalreporter").write_line(
            "model coverage: these registered models are built by no case and no test: "
            + ", ".join(f"{m}:{e}:{model}" for m, e, model in missing), red=True)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
