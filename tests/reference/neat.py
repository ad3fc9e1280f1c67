"""The NEAT mutator with the thesis's operator variants (thesis §4.2, fig. 20, table 2).

Convention (one for every mutator): `mutate(genome, rng)` changes the genome in place, drawing
every random choice from `rng`, and returns the names of the operators that changed it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reference.innovation import InnovationRegistry
from rtneat.config import MutationConfig
from rtneat.genome.genes import ConnectionGene, NodeGene, NodeType
from rtneat.genome.genome import Genome, valid_new_pairs


@dataclass
class NEATMutator:
    """Each operator fires with its own probability, in the order of the thesis's fig. 20."""

    params: MutationConfig
    registry: InnovationRegistry
    hidden_activation: str = "sigmoid"
    hidden_response: float = 1.0

    def mutate(self, genome: Genome, rng: np.random.Generator) -> list[str]:
        p = self.params
        applied = []
        draws = rng.random(6)
        if draws[0] < p.add_connection_prob and add_connection(genome, self.registry, rng, p):
            applied.append("add_connection")
        if draws[1] < p.remove_connection_prob and remove_connection(genome, rng):
            applied.append("remove_connection")
        if draws[2] < p.add_node_prob and add_node(
            genome, self.registry, rng, self.hidden_activation, self.hidden_response, p.weight_bound
        ):
            applied.append("add_node")
        if draws[3] < p.remove_node_prob and remove_node(genome, rng, p.remove_node_threshold):
            applied.append("remove_node")
        if draws[4] < p.mutate_state_prob and mutate_state(genome, rng):
            applied.append("mutate_state")
        if draws[5] < p.mutate_weight_prob and mutate_weight(genome, rng, p):
            applied.append("mutate_weight")
        return applied


def add_connection(
    genome: Genome, registry: InnovationRegistry, rng: np.random.Generator, p: MutationConfig
) -> bool:
    """Connect a pair drawn uniformly among all valid unconnected pairs (thesis §4.2, fig. 17).

    Fails only when no valid pair is left; never rejection-samples. The weight is drawn from
    N(mutate_weight_mean, mutate_weight_dev), then clamped to ±weight_bound.
    """
    pairs = valid_new_pairs(genome)
    if not pairs:
        return False
    a, b = pairs[int(rng.integers(len(pairs)))]
    inn = registry.connection(a, b)
    weight = clamp(float(rng.normal(p.mutate_weight_mean, p.mutate_weight_dev)), p.weight_bound)
    genome.connections[inn] = ConnectionGene(inn, a, b, weight, True)
    return True


def remove_connection(genome: Genome, rng: np.random.Generator) -> bool:
    """Physically remove a random connection, so the opposite direction becomes possible."""
    if not genome.connections:
        return False
    keys = list(genome.connections)
    del genome.connections[keys[int(rng.integers(len(keys)))]]
    return True


def add_node(
    genome: Genome,
    registry: InnovationRegistry,
    rng: np.random.Generator,
    activation: str = "sigmoid",
    response: float = 1.0,
    bound: float = 0.0,
) -> bool:
    """Split an enabled connection a→b: disable it, add a→h with weight 1 and h→b with its weight
    (both clamped to ±bound; 0 is none)."""
    enabled = [c for c in genome.connections.values() if c.enabled]
    if not enabled:
        return False
    old = enabled[int(rng.integers(len(enabled)))]
    node = registry.split_node(old.in_node, old.out_node, genome.nodes)
    genome.nodes[node] = NodeGene(node, NodeType.HIDDEN, activation, response)
    genome.connections[old.innovation] = old._replace(enabled=False)
    first = registry.connection(old.in_node, node)
    second = registry.connection(node, old.out_node)
    genome.connections[first] = ConnectionGene(first, old.in_node, node, clamp(1.0, bound), True)
    weight = clamp(old.weight, bound)
    genome.connections[second] = ConnectionGene(second, node, old.out_node, weight, True)
    return True


def remove_node(genome: Genome, rng: np.random.Generator, threshold: int) -> bool:
    """Remove a random hidden node with at most `threshold` in+out connections, and those connections."""
    degree = dict.fromkeys(genome.hidden_ids, 0)
    for c in genome.connections.values():
        if c.in_node in degree:
            degree[c.in_node] += 1
        if c.out_node in degree:
            degree[c.out_node] += 1
    candidates = [n for n, d in degree.items() if d <= threshold]
    if not candidates:
        return False
    node = candidates[int(rng.integers(len(candidates)))]
    del genome.nodes[node]
    for inn in [i for i, c in genome.connections.items() if node in (c.in_node, c.out_node)]:
        del genome.connections[inn]
    return True


def mutate_state(genome: Genome, rng: np.random.Generator) -> bool:
    """Toggle a random connection's enabled flag."""
    if not genome.connections:
        return False
    keys = list(genome.connections)
    inn = keys[int(rng.integers(len(keys)))]
    gene = genome.connections[inn]
    genome.connections[inn] = gene._replace(enabled=not gene.enabled)
    return True


def mutate_weight(genome: Genome, rng: np.random.Generator, p: MutationConfig) -> bool:
    """Mutate one random connection's weight (the thesis), or with weight_mutation "each" every
    connection's, each with probability weight_gene_prob (Stanley's NEAT)."""
    if not genome.connections:
        return False
    keys = list(genome.connections)
    if p.weight_mutation == "one":
        keys = [keys[int(rng.integers(len(keys)))]]
    changed = False
    for inn in keys:
        if p.weight_mutation == "one" or rng.random() < p.weight_gene_prob:
            gene = genome.connections[inn]
            genome.connections[inn] = gene._replace(weight=new_weight(gene.weight, rng, p))
            changed = True
    return changed


def new_weight(weight: float, rng: np.random.Generator, p: MutationConfig) -> float:
    """Perturbed by N(0, perturb_weight_dev) with probability perturb_weight_prob, else replaced by
    N(mutate_weight_mean, mutate_weight_dev); clamped to ±weight_bound."""
    if rng.random() < p.perturb_weight_prob:
        weight = weight + float(rng.normal(0.0, p.perturb_weight_dev))
    else:
        weight = float(rng.normal(p.mutate_weight_mean, p.mutate_weight_dev))
    return clamp(weight, p.weight_bound)


def clamp(weight: float, bound: float) -> float:
    """The weight within [-bound, bound]; bound 0 means unbounded."""
    return min(max(weight, -bound), bound) if bound > 0 else weight
