"""Speciation, the rtNEAT replacement loop, and the genome protocol it runs on."""

from rtneat.evolution.protocol import GenomeOps, NeatOps
from rtneat.evolution.rtneat import Replacement, RtNeat, replacement_interval
from rtneat.evolution.species import Speciation, Species, adjusted_fitness

__all__ = [
    "GenomeOps",
    "NeatOps",
    "Replacement",
    "RtNeat",
    "Speciation",
    "Species",
    "adjusted_fitness",
    "replacement_interval",
]
