"""Pre-flight stability limits: computed from a scene before it runs, enforced by the runner."""
from __future__ import annotations

from dataclasses import dataclass

from .schema import SceneError


@dataclass(frozen=True)
class Limit:
    """A bound on one scene key: value < bound (or value > bound when `lower`), refused when
    violated; refuse=False makes it a warning that is recorded in the result's notes."""

    key: str
    value: float
    bound: float
    reason: str
    refuse: bool = True
    lower: bool = False

    @property
    def violated(self) -> bool:
        # the limits are strict: dt < bound, tau > 1/2
        return self.value <= self.bound if self.lower else self.value >= self.bound


def enforce(scene, limits, unsafe: bool = False) -> list[str]:
    """Raise SceneError for the first refused limit (unless unsafe); return warnings as notes."""
    notes = []
    for lim in limits:
        if not lim.refuse:
            notes.append(f"warning: {lim.reason}")
        elif lim.violated:
            text = (f"{lim.key} = {lim.value:.6g} {'is at or below' if lim.lower else 'exceeds'} the stability "
                    f"limit {lim.bound:.6g}: {lim.reason}")
            if not unsafe:
                raise SceneError(scene.path, lim.key, text + "; pass --unsafe to run it anyway")
            notes.append(f"unsafe: {text}")
    return notes
