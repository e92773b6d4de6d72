"""The cross-method Poiseuille figure: SPH, LBM and LGA measured on the same norm."""
import numpy as np

from validate.benchmarks.poiseuille_methods import poiseuille_methods


def test_all_three_methods_on_one_figure():
    res = poiseuille_methods(quick=True)
    by = {}
    for r in res["rows"]:
        by.setdefault(r["method"], []).append(r)
    assert len(by) == 3, res["notes"]
    for method, rows in by.items():
        assert all(np.isfinite(r["error"]) and r["wall_s"] > 0 for r in rows), method
        assert rows[-1]["error"] < rows[0]["error"], f"{method}: error does not fall with resolution"
    lbm = by["LBM (reference, numba)"]
    assert abs(np.log2(lbm[0]["error"] / lbm[1]["error"]) - 2) < 0.1, "LBM BGK channel is second order"
    assert res["plot"]["x"] == "wall_s" and res["plot"]["group"] == "method"
