"""partival's reference engines: compact numpy implementations of the chapter's methods.

Each module registers its method and effect models with `reference.effects` on import.
"""
