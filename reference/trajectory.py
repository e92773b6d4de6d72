"""The one result type every engine returns, so observables never depend on the engine."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Trajectory:
    """Sampled state of a run.

    t: (S,) sample times, s; x, v: (S, N, d) positions (m) and velocities (m/s), or None for
    field methods; energy: (S,) total energy, J, when the method has one; fields: other sampled
    arrays by name (grids, damage, ...); meta: engine, steps, dt, setup_s, run_s, notes (list of
    str: substitutes and warnings the engine recorded).
    """

    t: np.ndarray
    x: np.ndarray | None = None
    v: np.ndarray | None = None
    energy: np.ndarray | None = None
    fields: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)


class Diverged(RuntimeError):
    """A run left the finite, bounded regime; raised by the engine, never a NaN result."""

    def __init__(self, step: int, time: float, reason: str):
        self.step, self.time, self.reason = step, time, reason
        super().__init__(f"diverged at step {step} (t = {time:.6g}): {reason}")
