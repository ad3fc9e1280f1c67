"""Genomes compiled into arrays; batched evaluation."""

from rtneat.network.phenotype import Network, compile_genome

__all__ = ["Network", "compile_genome"]
