"""Genomes compiled into arrays; batched evaluation."""

from rtneat.network.phenotype import Phenotype, compile_genome
from rtneat.network.population import PopulationNetwork
from rtneat.network.rownet import Network

__all__ = ["Network", "Phenotype", "PopulationNetwork", "compile_genome"]
