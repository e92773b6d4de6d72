"""Shared pure theory: geometry both the engines and the judges may import (numpy/scipy only,
importing no engine and nothing of validate; .importlinter enforces it). A judge that uses it
must still compare a measurement of the engine against it.

- lattices: lattice sites, bonds, Maxwell counting and homogenised elastic constants (10.2.4).
"""
