"""Genes, the innovation registry, the feed-forward invariant, distance and crossover."""

from rtneat.genome.crossover import crossover
from rtneat.genome.distance import compatibility_distance
from rtneat.genome.genes import ACTIVATIONS, ConnectionGene, NodeGene, NodeType
from rtneat.genome.genome import (
    MODES,
    Genome,
    initial_genome,
    topological_order,
    valid_new_pairs,
    validate_genome,
)
from rtneat.genome.innovation import InnovationRegistry

__all__ = [
    "ACTIVATIONS",
    "MODES",
    "ConnectionGene",
    "Genome",
    "InnovationRegistry",
    "NodeGene",
    "NodeType",
    "compatibility_distance",
    "crossover",
    "initial_genome",
    "topological_order",
    "valid_new_pairs",
    "validate_genome",
]
