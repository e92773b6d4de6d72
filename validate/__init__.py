"""partival's validation layer: adapters, observables, checks, measurements, store, report."""
