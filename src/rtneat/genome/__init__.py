"""Genomes: the edge form (`Genome`, genes, the validator), the store of rows the core works
on, the innovation registry, crossover and the compatibility distance."""

from rtneat.genome.genes import ACTIVATIONS, ConnectionGene, NodeGene, NodeType
from rtneat.genome.genome import (
    MODES,
    Genome,
    initial_genome,
    topological_order,
    valid_new_pairs,
    validate_genome,
)
from rtneat.genome.innovation import Registry, new_registry

__all__ = [
    "ACTIVATIONS",
    "MODES",
    "ConnectionGene",
    "Genome",
    "Registry",
    "NodeGene",
    "NodeType",
    "initial_genome",
    "new_registry",
    "topological_order",
    "valid_new_pairs",
    "validate_genome",
]
