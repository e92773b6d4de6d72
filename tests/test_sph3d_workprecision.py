"""Work-precision of the 3D SPH cases judged against experiment and correlation (issue 28): the
column's front against Martin & Moyce and the drop's largest spreading against 0.87 Re^(1/5),
error against wall time on the reference, LAMMPS an n/a row with its adapter's reason. Quick
mode: two points each; the errors are the ones the cases' own checks measure at those
resolutions (column 0.0999 at a/6, 0.0647 at a/8; drop 0.148 at R/4, 0.092 at R/5)."""
import pytest

from partival.validate import cases
from partival.validate.workprecision import workprecision


@pytest.mark.parametrize("case, errors", [("column_3d", (0.0999, 0.0647)), ("drop_3d", (0.1478, 0.0920))])
def test_the_error_falls_with_dx_and_lammps_says_why_not(case, errors):
    rows = workprecision(cases.load(f"cases/sph/{case}.toml", quick=True))
    ref = sorted((r for r in rows if r["engine"] == "reference"), key=lambda r: -r["value"])  # coarse first
    assert [r["error"] for r in ref] == pytest.approx(errors, abs=2e-4)
    assert all(r["median_s"] > 0 for r in ref)  # timed (their ratio is the figure's, not a test's)
    na = [r for r in rows if r["engine"] == "lammps"]
    assert len(na) == 1 and na[0]["status"] == "n/a" and na[0]["reason"]
