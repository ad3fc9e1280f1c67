"""Genomes compiled into arrays; batched evaluation."""

from rtneat.network.phenotype import Network, compile_genome
from rtneat.network.population import PopulationNetwork

__all__ = ["Network", "PopulationNetwork", "compile_genome"]
