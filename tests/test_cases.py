"""Every case file loads, and every case passes in its short ([quick]) mode in every engine
it names; every convergence and stability study it declares passes too (STYLE.md 10)."""
import pytest

from partival.validate.convergence import converge
from partival.validate.runner import run_case
from partival.validate.stability import stability
from shipped import IDS, load

SCENES = {c: load(c) for c in IDS}  # collected once (a load checks every override: ~10 ms)


@pytest.mark.parametrize("cid", IDS)
def test_case_runs_and_passes(cid):
    scene = load(cid, quick=True)
    for engine in scene.engines:
        row = run_case(scene, engine)
        assert row["status"] in ("pass", "n/a"), (cid, engine, row["error"], row["checks"])
        if row["status"] == "n/a":
            assert row["error"], "an n/a result must say why"


@pytest.mark.parametrize("cid", [c for c in IDS if SCENES[c].convergence])
def test_convergence_orders(cid):
    scene = load(cid, quick=True)
    for row in converge(scene):
        assert row["passed"], (f"{cid} {row['name']}: observed order {row['observed_order']:.3f}, "
                               f"expected {row['expected_order']} +- {row['tolerance']}; "
                               f"finest error {row['finest_error']:.3e} (cap {row['max_error']:.3e})")


@pytest.mark.parametrize("cid", [c for c in IDS if SCENES[c].stability])
def test_stability_boundaries(cid):
    scene = load(cid, quick=True)
    for row in stability(scene):
        assert row["bracketed"], f"{cid} {row['name']}: boundary not bracketed: {row['probes']}"
        assert row["passed"], (f"{cid} {row['name']}: measured {row['measured']:.6g} vs theory "
                               f"{row['theory']:.6g} (tolerance {row['tolerance']})")
