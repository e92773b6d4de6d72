"""Pre-flight stability limits: computed from a scene before it runs, enforced by the runner."""
from __future__ import annotations

from dataclasses import dataclass

from .schema import SceneError


@dataclass(frozen=True)
class Limit:
    """A bound on one scene key: key <= bound (refuse) or a warning (refuse=False)."""

    key: str
    value: float
    bound: float
    reason: str
    refuse: bool = True

    @property
    def violated(self) -> bool:
        return self.value >= self.bound  # the limits are strict: dt < bound


def enforce(scene, limits, unsafe: bool = False) -> list[str]:
    """Raise SceneError for the first refused limit (unless unsafe); return warnings as notes."""
    notes = []
    for lim in limits:
        if not lim.refuse:
            notes.append(f"warning: {lim.reason}")
        elif lim.violated:
            text = (f"{lim.key} = {lim.value:.6g} exceeds the stability limit {lim.bound:.6g}: "
                    f"{lim.reason}")
            if not unsafe:
                raise SceneError(scene.path, lim.key, text + "; pass --unsafe to run it anyway")
            notes.append(f"unsafe: {text}")
    return notes
