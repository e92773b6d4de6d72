"""numba kernels of the lattice gas; import .kernels explicitly (it imports numba)."""
