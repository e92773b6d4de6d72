"""Effect models of the lattice gases: collision rules (HPP, FHP-I/II/III), channel walls and
momentum-injection forcing (Frisch et al. 1987, Complex Systems 1:649)."""
from __future__ import annotations

import numpy as np

from .. import effects as fx
from ..schema import Field
from . import rules as R


@fx.term("lattice_gas", "collision", "hpp", stage="collide",
         params={"chirality": Field("str", "random", "unused (HPP is deterministic)",
                                    ("random", "alternating"))})
def hpp(p, system):
    """HPP head-on collision {0, 2} <-> {1, 3} (Hardy, de Pazzis & Pomeau 1976)."""
    return dict(table=R.hpp_table(), code=1, chirality=p["chirality"])


@fx.term("lattice_gas", "collision", "fhp1", stage="collide",
         params={"chirality": Field("str", "random", "choice between the two head-on outcomes",
                                    ("random", "alternating"))})
def fhp1(p, system):
    """FHP-I: head-on pairs rotate by +-60 degrees, symmetric triples by 60 (Fig. 10.4)."""
    return dict(table=R.fhp_table("fhp1"), code=2, chirality=p["chirality"])


@fx.term("lattice_gas", "collision", "fhp2", stage="collide",
         params={"chirality": Field("str", "random", "choice between the two head-on outcomes",
                                    ("random", "alternating"))})
def fhp2(p, system):
    """FHP-II: FHP-I with spectator rest particles plus rest + moving <-> two moving."""
    return dict(table=R.fhp_table("fhp2"), code=3, chirality=p["chirality"])


@fx.term("lattice_gas", "collision", "fhp3", stage="collide",
         params={"chirality": Field("str", "random", "choice between two outcomes of a class",
                                    ("random", "alternating"))})
def fhp3(p, system):
    """FHP-III: collision-saturated, every state goes to another of its (mass, momentum)
    class (look-up-table engine only)."""
    return dict(table=R.fhp3_table(), code=4, chirality=p["chirality"])


@fx.term("lattice_gas", "walls", "channel", stage="boundary",
         params={"moving_probability": Field("float", 0.0, "top wall drive: probability per "
                                             "wall site and step of the +x move", low=0.0, high=1.0,
                                             low_inclusive=True)})
def channel(p, system):
    """Solid rows 0 and ny-1 with bounce-back (no slip); the top wall moves toward +x when
    moving_probability > 0 (reflected particles turned downstream: 2 -> 1, 4 -> 5)."""
    ny, nx = system["shape"]
    solid = np.zeros((ny, nx), bool)
    solid[[0, ny - 1]] = True
    moving = np.zeros((ny, nx), bool)
    digits = ()
    if p["moving_probability"] > 0:
        moving[ny - 1] = True
        digits = R.probability_digits(p["moving_probability"])
    return dict(solid=solid, moving=moving, wall_digits=digits)


@fx.term("lattice_gas", "forcing", "momentum_injection", stage="force",
         params={"probability": Field("float", doc="probability per fluid site and step of the "
                                      "reversal -x -> +x (x-momentum +2)", low=0.0, high=1.0)})
def momentum_injection(p, system):
    """Body force by momentum injection (Frisch et al. 1987 Sec. 8; d'Humieres & Lallemand
    1987): mean force per site 2 p P(n_-x = 1, n_+x = 0)."""
    return dict(force_digits=R.probability_digits(p["probability"]))
