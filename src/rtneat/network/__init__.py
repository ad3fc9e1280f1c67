"""Genomes laid out once per birth (`layout`), evaluated one network on a batch of rows
(`network`) or the whole population in one call (`population`)."""

from rtneat.network.layout import Layout, genome_layout, row_layout
from rtneat.network.network import Network
from rtneat.network.population import PopulationNetwork

__all__ = ["Layout", "Network", "PopulationNetwork", "genome_layout", "row_layout"]
