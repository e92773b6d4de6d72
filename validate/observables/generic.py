"""Observables every method with an energy shares."""
from __future__ import annotations

import numpy as np

from . import observable


def _e0(traj):
    return max(abs(float(traj.energy[0])), 1e-300)


@observable("energy_drift")
def energy_drift(traj, scene) -> float:
    """max_t |E(t) - E(0)| / |E(0)|: the bounded energy error of a symplectic integrator."""
    return float(np.max(np.abs(traj.energy - traj.energy[0])) / _e0(traj))


@observable("energy_trend")
def energy_trend(traj, scene) -> float:
    """Secular drift: |least-squares slope of E(t)| * duration / |E(0)| (0 for no drift)."""
    t, e = traj.t, traj.energy
    slope = np.polyfit(t - t.mean(), e, 1)[0]
    return float(abs(slope) * (t[-1] - t[0]) / _e0(traj))


@observable("energy_growth")
def energy_growth(traj, scene) -> float:
    """E(t_end) / E(0)."""
    return float(traj.energy[-1] / traj.energy[0])
