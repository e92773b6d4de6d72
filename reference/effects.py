"""The registry of methods and of effects (method x effect x model); it is also the scene schema.

A method registers the schemas of its `[geometry]`, `[initial]` and `[time]` tables and the
stage order of its terms. An effect model registers its parameters and a factory; a scene's
`[effects.<name>]` table picks a model and sets its parameters. `build_terms` builds ONLY
the declared effects, in the method's stage order: an undeclared effect is never constructed.

Adding a model is one factory function and one `@term(...)` line (cf. LAMMPS GRANULAR's
sub-model table, granular_model.h).
"""
from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass, field
from typing import Callable

from .schema import REQUIRED, Field


@dataclass(frozen=True)
class MethodSpec:
    name: str
    title: str
    sections: dict  # section name -> {key: Field}
    stages: tuple  # term stage order
    chapter: str = ""  # chapter section, e.g. "10.2.2"


@dataclass(frozen=True)
class TermSpec:
    method: str
    effect: str
    model: str
    params: dict  # key -> Field
    factory: Callable
    stage: str
    needs: tuple = ()
    doc: str = ""


@dataclass
class Term:
    """A built effect: the callables a method's engine uses (force, energy, ...) plus its spec."""

    spec: TermSpec
    params: dict
    parts: dict = field(default_factory=dict)

    def __getattr__(self, name):
        try:
            return self.__dict__["parts"][name]
        except KeyError:
            raise AttributeError(name) from None


METHODS: dict[str, MethodSpec] = {}
TERMS: dict[tuple[str, str], dict[str, TermSpec]] = {}


def method(name: str, title: str, sections: dict, stages: tuple, chapter: str = "") -> MethodSpec:
    spec = MethodSpec(name, title, sections, tuple(stages), chapter)
    METHODS[name] = spec
    return spec


def term(method: str, effect: str, model: str, *, stage: str, params: dict | None = None,
         needs: tuple = ()):
    """Register `factory(params, system) -> dict of callables` as model `model` of `effect`."""

    def register(factory):
        spec = TermSpec(method, effect, model, dict(params or {}), factory, stage, tuple(needs),
                        (factory.__doc__ or "").strip())
        TERMS.setdefault((method, effect), {})[model] = spec
        return factory

    return register


def effects_of(method: str) -> dict[str, dict[str, TermSpec]]:
    load_all()
    return {e: models for (m, e), models in sorted(TERMS.items()) if m == method}


def build_terms(scene, system) -> list[Term]:
    """Construct the declared effects of `scene` only, ordered by the method's stages."""
    stages = METHODS[scene.method].stages
    terms = []
    for name, eff in scene.effects.items():
        spec = TERMS[(scene.method, name)][eff.model]
        terms.append(Term(spec, dict(eff.params), spec.factory(dict(eff.params), system)))
    terms.sort(key=lambda t: stages.index(t.spec.stage))
    return terms


def needs(terms) -> set:
    return {n for t in terms for n in t.spec.needs}


_LOADED = False


def load_all():
    """Import every module of `reference` once, so each registers its method and terms."""
    global _LOADED
    if _LOADED:
        return
    _LOADED = True
    import reference

    for mod in pkgutil.iter_modules(reference.__path__):
        importlib.import_module(f"reference.{mod.name}")


def field_doc(key: str, f: Field) -> str:
    default = "required" if f.default is REQUIRED else f"default {f.default!r}"
    choices = f"; one of {', '.join(map(str, f.valid()))}" if f.choices else ""
    return f"`{key}` ({f.describe()}, {default}{choices}): {f.doc}"
