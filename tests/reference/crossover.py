"""Crossover of two genomes aligned by historical marking (thesis §2.8, Stanley 2002 §3.2)."""

from __future__ import annotations

from reference.graph import reaches, successors
from rtneat.genome.genes import ConnectionGene
from rtneat.genome.genome import Genome


def crossover(a: Genome, b: Genome, weight_blend_factor: float) -> Genome:
    """Child of `a` and `b`; deterministic, so it takes no random source.

    Matching genes blend their weights, `w = b·w_fitter + (1 − b)·w_other`, and take the fitter
    parent's enabled flag. Disjoint and excess genes come from the fitter parent, from both when
    fitness is equal (then `a` counts as the fitter for matching genes); a gene of the other parent
    that would close a cycle in a feed-forward child is dropped.
    """
    fa = a.fitness if a.fitness is not None else 0.0
    fb = b.fitness if b.fitness is not None else 0.0
    fitter, other = (b, a) if fb > fa else (a, b)
    blend, rest = weight_blend_factor, 1.0 - weight_blend_factor
    connections: dict[int, ConnectionGene] = {}
    other_conns = other.connections
    for inn, gene in fitter.connections.items():
        match = other_conns.get(inn)
        if match is not None:
            w = blend * gene.weight + rest * match.weight
            gene = ConnectionGene(inn, gene.in_node, gene.out_node, w, gene.enabled)
        connections[inn] = gene
    nodes = dict(fitter.nodes)
    child = Genome(nodes, connections, fitter.mode)
    if fa == fb:
        _add_genes_of_equal_parent(child, other)
    return child


def _add_genes_of_equal_parent(child: Genome, other: Genome) -> None:
    extra = [g for inn, g in other.connections.items() if inn not in child.connections]
    if not extra:
        return
    feedforward = child.mode == "feedforward"
    adjacency = successors(child) if feedforward else {}
    for gene in extra:
        ends_known = gene.in_node in child.nodes and gene.out_node in child.nodes
        if feedforward and ends_known and reaches(adjacency, gene.out_node, gene.in_node):
            continue
        for end in (gene.in_node, gene.out_node):
            if end not in child.nodes:
                child.nodes[end] = other.nodes[end]
                adjacency.setdefault(end, [])
        child.connections[gene.innovation] = gene
        if feedforward:
            adjacency[gene.in_node].append(gene.out_node)
