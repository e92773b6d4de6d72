"""The lbmpy peer runs the same Poiseuille and Taylor-Green scenes with the same collision model,
forcing and boundaries: the fields agree to round-off-level tolerances (one child process)."""
import importlib.util

import numpy as np
import pytest

from reference import lbm
from validate import cases
from validate.adapters import lbmpy_engine
from validate.adapters.child import run_isolated

pytestmark = pytest.mark.skipif(importlib.util.find_spec("lbmpy") is None,
                                reason="lbmpy is not installed")


def test_lbmpy_fields_agree_with_the_reference():
    # fixed step counts (no steady stop): lbmpy reads the initial velocity without Guo's F/2
    # shift, a transient that has decayed to e^-40 after these steps.
    fixed = {"time.steady_tol": 0.0, "time.t_viscous": 0.0}
    channel = cases.load("lbm.poiseuille", {"effects.collision.model": "trt", "effects.collision.tau": 0.6,
                                            "effects.walls.top_velocity": 0.01, **fixed, "time.steps": 32000})
    periodic = cases.load("lbm.taylor_green", {"geometry.dx": 0.0625})
    scenes = [channel, periodic]
    outs = run_isolated(lbmpy_engine.run_many, [lbmpy_engine.spec_of(s) for s in scenes], timeout=600)
    for s, out in zip(scenes, outs):
        ref = lbm.simulate(s)
        u, uref = out["u"][-1], ref.fields["u"][-1]
        scale = np.abs(uref).max()
        assert out["steps"] == ref.meta["steps"], (s.id, out["steps"], ref.meta["steps"])
        diff = np.abs(u - uref).max() / scale
        assert diff < 1e-11, f"{s.id}: lbmpy velocity differs from the reference by {diff:.2e} (relative)"
        drho = np.abs(out["rho"][-1] - ref.fields["rho"][-1]).max()
        # round-off accumulates over the 3.2e4 steps (~ eps * steps = 7e-12)
        assert drho < 1e-10, f"{s.id}: lbmpy density differs by {drho:.2e}"
