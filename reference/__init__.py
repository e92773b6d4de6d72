"""partival's reference engines: compact numpy implementations of the chapter's methods.

Each module registers its method and effect models with `partival.reference.effects` on import.
"""

from .jitlock import install as _install_jitlock

_install_jitlock()  # before any kernel module imports numba (partival.reference.jitlock)
