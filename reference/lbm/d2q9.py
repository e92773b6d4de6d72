"""The D2Q9 lattice (chapter 10.3.2; Qian, d'Humieres & Lallemand 1992, Europhys. Lett. 17:479):
velocities c_a (9, 2), weights w_a (9,), the opposite direction of each, the lattice sound speed
squared c_s^2 = 1/3 (lattice units dx = dt = 1), and TRT's magic parameter 3/16 (Ginzburg,
Verhaeghe & d'Humieres 2008)."""
from __future__ import annotations

import numpy as np

C = np.array([(0, 0), (1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, 1), (-1, -1), (1, -1)])
W = np.array([4 / 9] + [1 / 9] * 4 + [1 / 36] * 4)
OPP = np.array([0, 3, 4, 1, 2, 7, 8, 5, 6])
CS2 = 1.0 / 3.0
MAGIC_TRT = 3.0 / 16.0
