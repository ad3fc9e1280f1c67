"""NEAT operators, historical marking, crossover and the compatibility distance."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from rtneat.config import MutationConfig
from rtneat.genome import (
    ConnectionGene,
    Genome,
    InnovationRegistry,
    NodeGene,
    NodeType,
    compatibility_distance,
    crossover,
    initial_genome,
    valid_new_pairs,
)
from rtneat.genome.genome import first_hidden_id
from rtneat.mutation.neat import add_connection, add_node, remove_connection, remove_node

P = MutationConfig()


def fig17_genome() -> tuple[Genome, InnovationRegistry]:
    """Thesis fig. 17: after removing node 1 and adding it back, four pairs are unconnected."""
    nodes = {
        0: NodeGene(0, NodeType.INPUT, "identity"),
        1: NodeGene(1, NodeType.BIAS, "identity"),
        2: NodeGene(2, NodeType.OUTPUT),
        3: NodeGene(3, NodeType.HIDDEN),
        4: NodeGene(4, NodeType.HIDDEN),
    }
    registry = InnovationRegistry(next_node=5)
    inn = registry.connection(3, 2)
    genome = Genome(nodes, {inn: ConnectionGene(inn, 3, 2, 1.0)})
    return genome, registry


def test_add_connection_picks_every_valid_pair_with_equal_probability():
    genome, registry = fig17_genome()
    pairs = valid_new_pairs(genome)
    rng = np.random.default_rng(17)
    counts = dict.fromkeys(pairs, 0)
    draws = 6000
    for _ in range(draws):
        trial = genome.copy()
        assert add_connection(trial, registry, rng, P)
        (new,) = trial.pairs() - genome.pairs()
        counts[new] += 1
    observed = np.array(list(counts.values()))
    result = stats.chisquare(observed)  # uniform expectation
    assert result.pvalue > 0.001, counts
    assert observed.min() > 0


def test_add_connection_never_creates_a_cycle_and_fails_only_when_full(rng):
    registry = InnovationRegistry(next_node=first_hidden_id(2, 1))
    genome = initial_genome(2, 1, registry, rng, connected=False)
    for _ in range(3):
        add_node(genome, registry, rng) if genome.connections else add_connection(
            genome, registry, rng, P
        )
    while valid_new_pairs(genome):
        assert add_connection(genome, registry, rng, P)
    assert not add_connection(genome, registry, rng, P)


def test_valid_pairs_of_a_feedforward_genome_exclude_reverse_edges_and_outputs():
    genome, _ = fig17_genome()
    pairs = set(valid_new_pairs(genome))
    assert (2, 3) not in pairs  # out of an output
    assert (3, 0) not in pairs and (4, 1) not in pairs  # into an input or bias
    assert (3, 4) in pairs and (4, 3) in pairs  # both directions open while unconnected
    inn = 99
    genome.connections[inn] = ConnectionGene(inn, 3, 4, 1.0)
    assert (4, 3) not in set(valid_new_pairs(genome))


def test_recurrent_mode_allows_back_edges_and_self_loops(rng):
    registry = InnovationRegistry(next_node=first_hidden_id(1, 1))
    genome = initial_genome(1, 1, registry, rng, connected=True, mode="recurrent")
    pairs = set(valid_new_pairs(genome))
    assert (2, 2) in pairs  # output self-loop
    assert all(b not in (0, 1) for _, b in pairs)


def test_the_same_split_gives_the_same_node_id_in_every_genome(rng):
    registry = InnovationRegistry(next_node=first_hidden_id(1, 1))
    a = initial_genome(1, 1, registry, rng, connected=True)
    b = a.copy()
    b.connections = {k: v for k, v in b.connections.items() if v.in_node == 0}
    a.connections = dict(b.connections)
    add_node(a, registry, rng)
    add_node(b, registry, rng)
    assert a.hidden_ids == b.hidden_ids
    assert set(a.connections) == set(b.connections)


def test_a_split_whose_node_id_is_taken_gets_a_fresh_id(rng):
    registry = InnovationRegistry(next_node=first_hidden_id(1, 1))
    genome = initial_genome(1, 1, registry, rng, connected=True)
    genome.connections = {k: v for k, v in genome.connections.items() if v.in_node == 0}
    add_node(genome, registry, rng)  # 0->2 disabled, 0->h->2
    (hidden,) = genome.hidden_ids
    old = next(c for c in genome.connections.values() if not c.enabled)
    genome.connections[old.innovation] = old._replace(enabled=True)
    for inn in [i for i, c in genome.connections.items() if c.out_node == hidden]:
        del genome.connections[inn]
    add_node(genome, registry, rng)  # splits 0->2 again: the registry's id is taken
    assert len(genome.hidden_ids) == 2 and hidden in genome.hidden_ids


def test_add_node_disables_the_split_gene_and_keeps_the_function_shape(rng):
    registry = InnovationRegistry(next_node=first_hidden_id(1, 1))
    genome = initial_genome(1, 1, registry, rng, connected=True)
    weights = {c.in_node: c.weight for c in genome.connections.values()}
    assert add_node(genome, registry, rng)
    (h,) = genome.hidden_ids
    disabled = [c for c in genome.connections.values() if not c.enabled]
    assert len(disabled) == 1
    old = disabled[0]
    into = next(c for c in genome.connections.values() if c.out_node == h)
    out_of = next(c for c in genome.connections.values() if c.in_node == h)
    assert into.weight == 1.0 and out_of.weight == weights[old.in_node]


def test_remove_connection_removes_the_gene_physically(rng):
    registry = InnovationRegistry(next_node=first_hidden_id(2, 1))
    genome = initial_genome(2, 1, registry, rng, connected=True)
    assert remove_connection(genome, rng)
    assert len(genome.connections) == 2


def test_remove_node_honours_its_threshold(rng):
    registry = InnovationRegistry(next_node=first_hidden_id(1, 1))
    genome = initial_genome(1, 1, registry, rng, connected=True)
    add_node(genome, registry, rng)  # the hidden node has 2 connections
    assert not remove_node(genome, rng, threshold=1)
    assert remove_node(genome, rng, threshold=2)
    assert not genome.hidden_ids
    assert all(
        c.in_node in genome.nodes and c.out_node in genome.nodes
        for c in genome.connections.values()
    )


def _genome(genes: dict[int, float]) -> Genome:
    nodes = {
        0: NodeGene(0, NodeType.INPUT, "identity"),
        1: NodeGene(1, NodeType.BIAS, "identity"),
        2: NodeGene(2, NodeType.OUTPUT),
    }
    for i in range(3, 20):
        nodes[i] = NodeGene(i, NodeType.HIDDEN)
    return Genome(nodes, {i: ConnectionGene(i, 0, 3 + i, w) for i, w in genes.items()})


def test_compatibility_distance_counts_excess_disjoint_and_weight_difference():
    a = _genome({0: 1.0, 1: 2.0, 3: 0.5, 6: 1.0, 7: 1.0})
    b = _genome({0: 1.5, 1: 2.0, 2: 1.0, 4: 1.0})
    # matching 0, 1 (|Δw| 0.5, 0); disjoint 2, 3, 4 (≤ 4, b's newest); excess 6, 7; N = 5
    expected = (1.0 * 2 + 2.0 * 3) / 5 + 0.5 * (0.5 / 2)
    assert compatibility_distance(a, b, 1.0, 2.0, 0.5) == pytest.approx(expected)
    assert compatibility_distance(a, a, 1.0, 1.0, 1.0) == 0.0
    assert compatibility_distance(a, b, 1, 1, 1) == compatibility_distance(b, a, 1, 1, 1)


def test_crossover_blends_matching_weights_and_takes_the_rest_from_the_fitter():
    fit = _genome({0: 1.0, 1: 2.0, 5: 3.0})
    weak = _genome({0: 0.0, 1: 1.0, 2: 4.0})
    fit.fitness, weak.fitness = 0.9, 0.1
    child = crossover(weak, fit, 0.7)
    assert child.connections[0].weight == pytest.approx(0.7)
    assert child.connections[1].weight == pytest.approx(0.7 * 2 + 0.3 * 1)
    assert set(child.connections) == {0, 1, 5}


def test_crossover_of_equally_fit_parents_takes_disjoint_genes_from_both():
    a = _genome({0: 1.0, 5: 3.0})
    b = _genome({0: 0.0, 2: 4.0})
    a.fitness = b.fitness = 0.5
    assert set(crossover(a, b, 0.7).connections) == {0, 2, 5}
