"""Mutators: genome in, genome changed in place (NEAT operators; the EDA mutator)."""

from rtneat.mutation.neat import NEATMutator

__all__ = ["NEATMutator"]
