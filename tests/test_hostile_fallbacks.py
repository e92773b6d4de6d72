"""Hostile input for the figure declaration (issue 26, no silent fallbacks): a case naming a
figure its method does not draw exits 2 naming the file and the key, before anything runs."""
import json

import pytest

from test_bad_inputs import cli

# (arguments, the key the message must name, a word it must contain)
REFUSED = [
    (["run", "lbm.couette", "--set", 'case.figures=["couette_profile", "nope"]'], "case.figures[1]",
     "unknown figure 'nope'"),
    (["run", "lattice_gas.sound_fhp1", "--set", 'case.figures=["profiles"]'], "case.figures[0]", "sound_mode"),
    (["run", "dem.hooke_wall", "--set", 'case.figures=["impact"]'], "case.figures[0]", "no named figures"),
    (["run", "lbm.couette", "--set", "case.figures=[]"], "case.figures", "list of strings"),
]


@pytest.mark.parametrize("args,key,word", REFUSED, ids=[a[1] + " " + a[-1] for a, _, _ in REFUSED])
def test_a_bad_figure_name_is_refused_with_exit_2(args, key, word, tmp_path):
    store = tmp_path / "store"
    r = cli(*args, store=store)
    out = r.stdout + r.stderr
    assert r.returncode == 2, (r.returncode, out[-2000:])
    assert "Traceback" not in out, out[-2000:]
    assert key in r.stderr and word in r.stderr and f"{args[1].replace('.', '/')}.toml" in r.stderr, r.stderr
    rows = [json.loads(line) for f in store.glob("*.jsonl") for line in f.read_text().splitlines()]
    assert rows and all(r["status"] == "error" and r["bad_input"] and r["wall_s"] == 0.0 for r in rows), rows
