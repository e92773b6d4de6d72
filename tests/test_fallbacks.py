"""No silent fallbacks (issue 26): each place that used to fall back without a word is an error,
an n/a with the reason, or a visible note. One test (or a few) per former fallback."""
import dataclasses
import sys
import traceback
import types

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from partival.reference import effects as fx  # noqa: E402
from partival.reference.schema import SceneError  # noqa: E402
from partival.validate import adapters, cases  # noqa: E402
from partival.validate.artifacts import FIGURES, declared, left_out, peer_run  # noqa: E402
from partival.validate.registry import Registry  # noqa: E402


def _engine(monkeypatch, name, **change):
    """Replace engine `name` by a copy with the given fields (supports=..., run=...)."""
    adapters.ENGINES.load()
    monkeypatch.setitem(adapters.ENGINES, name, dataclasses.replace(adapters.get(name), **change))


def _boom(scene):
    raise RuntimeError("the peer crashed")


# --- a peer's curve left out: said on the figure and in the log ------------------------------

def test_left_out_puts_the_reason_in_the_legend_and_on_stderr(capsys):
    scene = cases.load("dem.hooke_wall")
    fig, ax = plt.subplots()
    text = left_out(ax, scene, "LAMMPS", RuntimeError("no library"))
    labels = [h.get_label() for h in ax.get_legend_handles_labels()[0]]
    plt.close(fig)
    assert text == "error RuntimeError: no library"
    assert labels == ["LAMMPS left out: error RuntimeError: no library"], labels
    assert "[artifact] dem.hooke_wall: LAMMPS left out: error RuntimeError: no library" in capsys.readouterr().err


@pytest.mark.parametrize("change,words", [
    (dict(supports=lambda s: "LAMMPS is switched off in this test"), "LAMMPS is switched off in this test"),
    (dict(supports=lambda s: None, run=_boom), "error RuntimeError: the peer crashed"),
])
def test_dem_impact_figure_says_why_the_lammps_curve_is_missing(monkeypatch, tmp_path, capsys, change, words):
    from partival.validate.artifacts.dem import _impact_figure
    from partival.validate.runner import trajectory
    _engine(monkeypatch, "lammps", **change)
    scene = cases.load("dem.hooke_wall")
    title, path = _impact_figure(scene, trajectory(scene), tmp_path / "impact.png")
    assert path.is_file() and "LAMMPS left out" in title and words in title, title
    assert f"[artifact] dem.hooke_wall: LAMMPS left out: {words}" in capsys.readouterr().err


@pytest.mark.parametrize("change,words", [
    (dict(supports=lambda s: "LAMMPS is switched off in this test"), "LAMMPS is switched off in this test"),
    (dict(supports=_boom), "error RuntimeError: the peer crashed"),
])
def test_dem_body_page_says_why_there_is_no_lammps_input(monkeypatch, tmp_path, capsys, change, words):
    from partival.validate.artifacts.dem_bodies import lammps_input
    _engine(monkeypatch, "lammps", **change)
    title, path = lammps_input(cases.load("dem.drop_rigid", quick=True), tmp_path)
    assert words in title and words in path.read_text(), (title, path.read_text())
    assert f"[artifact] dem.drop_rigid: the LAMMPS input left out: {words}" in capsys.readouterr().err


def test_peer_run_gives_the_reason_or_the_error(monkeypatch):
    scene = cases.load("dem.hooke_wall")
    _engine(monkeypatch, "lammps", supports=lambda s: "not here")
    assert peer_run(scene, "lammps") == (None, "not here")
    _engine(monkeypatch, "lammps", supports=lambda s: None, run=_boom)
    tr, why = peer_run(scene, "lammps")
    assert tr is None and isinstance(why, RuntimeError) and "crashed" in str(why)


# --- the DEM contact loop: an unknown law code is an error, never Hertz -----------------------

def _pair_args(ncode, dcode):
    x = np.array([[0.0, 0.0, 0.0], [1.9e-3, 0.0, 0.0]])
    z = np.zeros((2, 3))
    return (x, z, z.copy(), np.full(2, 1e-3), np.ones(2), np.array([[0, 1]]), np.zeros((1, 3)),
            np.ones(3), np.zeros(3, bool), 1e5, ncode, dcode, 0.0, False, False, 1.0, 0.0, 0.0, False, 1e-6,
            np.zeros((2, 3)), np.zeros((2, 3)))


def test_contact_loop_refuses_an_unknown_law_code():
    from partival.reference.dem import kernels as K
    e, _ = K.pair_forces(*_pair_args(0, 0))
    assert e == pytest.approx(0.5 * 1e5 * 1e-4 ** 2), "Hooke energy of a 1e-4 m overlap"
    with pytest.raises(ValueError, match="normal-law"):
        K.pair_forces(*_pair_args(2, 0))
    with pytest.raises(ValueError, match="damping-law"):
        K.pair_forces(*_pair_args(0, 3))


@pytest.mark.parametrize("effect,model,key,code", [
    ("contact", "hooke", "ncode", 2), ("damping", "restitution", "dcode", 7)])
def test_a_model_declaring_an_unknown_kernel_code_is_refused(monkeypatch, effect, model, key, code):
    from partival.reference import dem
    spec = fx.TERMS[("dem", effect)][model]
    inner = spec.factory

    def odd(p, s):
        parts = dict(inner(p, s))
        if effect == "contact":
            parts["kernel"] = {**parts["kernel"], key: code}
        else:
            bound = parts["for_contact"]
            parts["for_contact"] = lambda ex: {**bound(ex), "kernel": {**bound(ex)["kernel"], key: code}}
        return parts
    monkeypatch.setitem(fx.TERMS[("dem", effect)], model, dataclasses.replace(spec, factory=odd))
    with pytest.raises(SceneError) as e:
        dem.Model(cases.load("dem.hooke_restitution"))
    assert e.value.key == f"effects.{effect}.model" and f"code {code}" in str(e.value), str(e.value)
    assert "does not compute" in str(e.value) and "numpy" in str(e.value)


# --- the Taichi peer: a material it does not translate is n/a, never a Tait fluid --------------

@pytest.fixture
def odd_material(monkeypatch):
    """An MPM material the reference has and the Taichi peer does not (registered for the test)."""
    fx.load_all()  # the MPM terms register on import (a worker given only this file had none yet)
    spec = fx.TERMS[("mpm", "material")]["neo_hookean"]
    monkeypatch.setitem(fx.TERMS[("mpm", "material")], "mooney_rivlin",
                        dataclasses.replace(spec, model="mooney_rivlin"))
    raw = cases.load("mpm.cross_engine").raw["effects"]["material"]
    return cases.load("mpm.cross_engine").override({"effects.material": {**dict(raw), "model": "mooney_rivlin"}})


def test_taichi_refuses_a_material_it_does_not_translate(odd_material):
    from partival.validate.adapters import taichi_mpm
    assert "taichi" not in sys.modules  # the check is pure: Taichi need not be installed
    why = taichi_mpm.scene_outside(odd_material)
    assert why and "mooney_rivlin" in why and "effects.material" in why and "fluid" in why, why
    assert taichi_mpm.ADAPTER.supports(odd_material) == why  # the reason, with or without Taichi
    assert taichi_mpm.scene_outside(cases.load("mpm.cross_engine")) is None
    with pytest.raises(ValueError, match="mooney_rivlin"):
        z, F = np.zeros((1, 1, 2)), np.eye(2)[None, None]
        taichi_mpm.energy(odd_material, np.ones(1), np.ones(1), z, z, F, None, [0, 0])


def test_taichi_material_codes_are_the_reference_laws():
    """The peer's material table names each law by the code its kernel computes; the reference's
    constants it passes along are those of the same law."""
    from partival.reference import mpm
    from partival.validate.adapters.taichi_mpm import MATERIALS
    for cid in ("mpm.cross_engine", "mpm.dam_break"):
        s = cases.load(cid)
        assert MATERIALS[s.effects["material"].model] == mpm.State(s).mat.code, cid


# --- figures: declared by the case, or a default that says what it shows -----------------------

SHIPPED = {  # the figures each case drew when they were chosen by case id
    "lbm.poiseuille": ("poiseuille_profiles", "wall_slip"), "lbm.couette": ("couette_profile",),
    "lbm.poiseuille_pressure": ("pressure_channel",), "lbm.cavity": ("cavity_centrelines",),
    "lbm.cavity_3d": ("cube_centrelines",), "lbm.cavity_3d_re100": ("cube_minima",),
    "lbm.cavity_3d_re400": ("cube_minima",),
    "lbm.stability": ("stability_map",), "lbm.taylor_green": None, "lbm.schaefer_turek": ("cylinder_wake",),
    "lbm.schaefer_turek_3d": ("cylinder_wake",),
    "lbm.shear_wave_3d": ("speed_slice_3d",), "lbm.taylor_green_3d": ("speed_slice_3d",), "lbm.duct": ("speed_slice_3d",),
    "lbm.stability_3d": None,
    "lattice_gas.poiseuille_fhp1": ("poiseuille_profile", "viscosity_vs_density"),
    "lattice_gas.poiseuille_fhp2": ("poiseuille_profile", "viscosity_vs_density"),
    "lattice_gas.poiseuille_fhp3": ("poiseuille_profile", "viscosity_vs_density"),
    "lattice_gas.couette_fhp1": ("couette_profile",), "lattice_gas.shear_fhp1": ("isotropy",),
    "lattice_gas.shear_hpp": ("isotropy",), "lattice_gas.sound_fhp1": ("sound_mode",),
    "lattice_gas.conservation": None,
}


def test_shipped_cases_declare_the_figures_they_drew():
    ids = {c for c in cases.discover() if c.split(".")[0] in ("lbm", "lattice_gas")}
    assert ids == set(SHIPPED)
    for cid, figs in SHIPPED.items():
        assert cases.load(cid).figures == figs, cid


@pytest.mark.parametrize("cid,sets,key,words", [
    ("lbm.couette", {"case.figures": ["couette_profile", "nope"]}, "case.figures[1]", "unknown figure 'nope'"),
    ("dem.hooke_wall", {"case.figures": ["impact"]}, "case.figures[0]", "has no named figures"),
])
def test_an_unknown_figure_is_a_scene_error(cid, sets, key, words):
    with pytest.raises(SceneError) as e:
        cases.load(cid, sets)
    assert e.value.key == key and words in str(e.value), str(e.value)
    if cid.startswith("lbm"):
        assert "couette_profile" in e.value.choices


def test_declared_figures_run_in_order(tmp_path):
    calls = []
    FIGURES["lbm"]  # the registry is filled
    s = cases.load("lbm.couette")
    orig = dict(FIGURES["lbm"])
    try:
        for name in orig:
            FIGURES["lbm"][name] = lambda sc, out, q, name=name: calls.append(name) or [(name, out)]
        assert declared(s.override({"case.figures": ["wall_slip", "couette_profile"]}), tmp_path, True,
                        lambda *a: pytest.fail("the default ran")) == [("wall_slip", tmp_path),
                                                                        ("couette_profile", tmp_path)]
    finally:
        FIGURES["lbm"].update(orig)


@pytest.mark.parametrize("cid,png", [("lbm.taylor_green", "speed.png"),
                                     ("lattice_gas.conservation", "occupation.png")])
def test_a_case_naming_no_figures_gets_the_default_that_says_what_it_shows(tmp_path, cid, png):
    from partival.validate.artifacts import ARTIFACTS
    s = cases.load(cid, quick=True)
    (title, path), = ARTIFACTS.load()[s.method](s, tmp_path, True)
    assert title.startswith("Default figure (the case names none in [case] figures)") and path.name == png
    assert path.stat().st_size > 1000


# --- registries: a duplicate name is an error naming both places ------------------------------

def test_registry_refuses_a_second_definition_of_a_name():
    r = Registry("probe", "partival.validate.artifacts")

    @r.register("x")
    def first():
        pass

    r.register("x")(first)  # the same definition again (a re-import) is no duplicate
    with pytest.raises(ValueError) as e:
        @r.register("x")
        def second():
            pass
    msg = str(e.value)
    assert "duplicate probe 'x'" in msg and "first" in msg and "second" in msg and "test_fallbacks.py" in msg
    assert r["x"] is first


def test_effect_registry_refuses_a_duplicate_model_and_method(monkeypatch):
    monkeypatch.setitem(fx.TERMS, ("dem", "contact"), dict(fx.TERMS[("dem", "contact")]))
    with pytest.raises(ValueError) as e:
        @fx.term("dem", "contact", "hooke", stage="normal")
        def hooke(p, system):
            return {}
    assert "duplicate model of dem effects.contact 'hooke'" in str(e.value)
    assert "reference/dem/terms.py" in str(e.value) and "test_fallbacks.py" in str(e.value)
    assert fx.TERMS[("dem", "contact")]["hooke"].factory.__module__ == "partival.reference.dem.terms"
    monkeypatch.setattr(fx, "METHODS", dict(fx.METHODS))
    with pytest.raises(ValueError) as e:
        fx.method("dem", "another DEM", {}, ())
    assert "duplicate method 'dem'" in str(e.value) and "partival.reference.dem" in str(e.value), str(e.value)


def test_engine_registry_refuses_a_second_engine_of_a_name():
    adapters.ENGINES.load()
    before = adapters.get("reference")
    with pytest.raises(ValueError) as e:
        adapters.register(adapters.Adapter("reference", lambda s: None, _boom))
    assert "duplicate engine 'reference'" in str(e.value) and "partival.validate.adapters.reference" in str(e.value)
    assert adapters.get("reference") is before


# --- the LAMMPS translators: only a missing module means n/a -----------------------------------

@pytest.fixture
def translators(tmp_path, monkeypatch):
    """Translator modules partival.validate.adapters.lammps_<name> written into tmp_path."""
    monkeypatch.setattr(adapters, "__path__", [*adapters.__path__, str(tmp_path)])

    def write(name, body):
        (tmp_path / f"lammps_{name}.py").write_text(body)
        monkeypatch.delitem(sys.modules, f"partival.validate.adapters.lammps_{name}", raising=False)
        return types.SimpleNamespace(method=name)
    return write


def test_a_broken_import_inside_a_translator_surfaces(translators):
    from partival.validate.adapters import lammps
    scene = translators("probebroken", "import not_a_module_of_partival_xyz\n")
    with pytest.raises(ModuleNotFoundError) as e:
        lammps._translator(scene)
    assert e.value.name == "not_a_module_of_partival_xyz"
    frames = traceback.extract_tb(e.tb)
    assert any(f.filename.endswith("lammps_probebroken.py") for f in frames), "the traceback shows the translator"


def test_no_translator_or_no_lammps_module_is_na(translators):
    from partival.validate.adapters import lammps
    assert lammps._translator(types.SimpleNamespace(method="probe_none")) == (
        None, "no LAMMPS translation for method 'probe_none'")
    scene = translators("probelmp", "import lammps.not_a_submodule_xyz\n")
    mod, why = lammps._translator(scene)
    assert mod is None and why.startswith("the lammps Python module is not installed"), why
    with pytest.raises(RuntimeError, match="no LAMMPS translation"):
        lammps._run(types.SimpleNamespace(method="probe_none"))
