"""Compiled fast paths of reference.lbm (imported on use only, so that loading the method
registry never pulls in numba)."""
