"""Per-case artifacts for the report: pictures, profiles, VTU files for ParaView.

A module `validate/artifacts/<method>.py` registers `@artifact(method)` on
`fn(scene, out: Path, quick: bool = False) -> list[(title, path)]`: it runs what it needs
(usually the reference engine on the scene: the report passes its scene, in quick mode when the
report is quick, and `quick` for the studies a picture runs of its own), writes files under `out`
(atomically: validate.results.atomic_write, or write then os.replace), and returns their titles
and paths. The report shows PNG/SVG files as images and links every other file. A failing
artifact is reported on the case page; it never stops the report.
"""
from __future__ import annotations

from ..registry import Registry

ARTIFACTS = Registry("artifact", "validate.artifacts")


def artifact(method: str):
    return ARTIFACTS.register(method)
