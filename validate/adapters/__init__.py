"""Engines: each adapter turns a Scene into the common Trajectory.

An adapter module registers `Adapter(name, supports, run)`: `supports(scene)` returns None or
the reason the engine cannot express the scene (the case is then n/a); `run(scene)` returns a
Trajectory. External engines run in a child process (`child.run_isolated`) so that a crash
of the engine is one case's error, never the suite's.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ..registry import Registry

ENGINES = Registry("engine", "validate.adapters")


@dataclass(frozen=True)
class Adapter:
    name: str
    supports: Callable
    run: Callable
    doc: str = ""


def register(adapter: Adapter) -> Adapter:
    ENGINES[adapter.name] = adapter
    return adapter


def get(name: str) -> Adapter:
    return ENGINES.get_fn(name)
