"""NEAT operators, historical marking, crossover and the compatibility distance, as shipped
(rows of a genome store); crossover and δ against the reference, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from helpers import MODES, assert_same_genome, population, store_holding, two_hidden_nodes
from reference.crossover import crossover
from reference.distance import compatibility_distance
from rtneat.config import MutationConfig
from rtneat.genome import (
    ConnectionGene,
    Genome,
    NodeGene,
    NodeType,
    Registry,
    initial_genome,
    new_registry,
    valid_new_pairs,
    validate_genome,
)
from rtneat.genome.crossover import crossover_row
from rtneat.genome.distance import clear_weights, dense_distance, scatter_weights
from rtneat.genome.genome import first_hidden_id
from rtneat.genome.innovation import registry_to_dict
from rtneat.genome.store import GenomeStore, copy_row, get_genome, put_genome
from rtneat.mutation.neat import (
    add_connection,
    add_node,
    free_pairs,
    mutate_state,
    mutate_weight,
    mutation_params,
    remove_connection,
    remove_node,
)

P = mutation_params(MutationConfig(), 0, 1.0, False)
RECURRENT = P._replace(recurrent=True)


def fig17_genome() -> tuple[Genome, Registry]:
    """Thesis fig. 17: after removing node 1 and adding it back, four pairs are unconnected."""
    registry = new_registry(5)
    inn = registry.connection(3, 2)
    genome = Genome(two_hidden_nodes(), {inn: ConnectionGene(inn, 3, 2, 1.0)})
    return genome, registry


def connected(inputs: int, rng: np.random.Generator) -> tuple[Genome, Registry, GenomeStore]:
    """A fully connected genome of `inputs` inputs and one output, and a store holding it."""
    registry = new_registry(first_hidden_id(inputs, 1))
    genome = initial_genome(inputs, 1, registry, rng, connected=True)
    return genome, registry, store_holding([genome])


def free_list(store: GenomeStore, row: int, recurrent: bool) -> list[tuple[int, int]]:
    """`free_pairs` as node-id pairs in its row-major order."""
    ids = store.node_id[row, : store.node_count[row]].tolist()
    sources, targets = np.nonzero(free_pairs(store, row, recurrent))
    return [(ids[k], ids[b]) for k, b in zip(sources.tolist(), targets.tolist(), strict=True)]


def test_add_connection_picks_every_valid_pair_with_equal_probability():
    genome, registry = fig17_genome()
    pairs = valid_new_pairs(genome)
    store = store_holding([genome, genome])
    rng = np.random.default_rng(17)
    counts = dict.fromkeys(pairs, 0)
    draws = 6000
    for _ in range(draws):
        copy_row(store, 0, store, 1)
        assert add_connection(store, 1, registry, rng, P)
        new = int(store.conn_count[1]) - 1
        counts[(int(store.src[1, new]), int(store.dst[1, new]))] += 1  # a valid pair only
    observed = np.array(list(counts.values()))
    result = stats.chisquare(observed)  # uniform expectation
    assert result.pvalue > 0.001, counts
    assert observed.min() > 0


def test_add_connection_never_creates_a_cycle_and_fails_only_when_full(rng):
    registry = new_registry(first_hidden_id(2, 1))
    store = store_holding([initial_genome(2, 1, registry, rng, connected=False)], mutations=40)
    for _ in range(3):
        if store.conn_count[0]:
            add_node(store, 0, registry, rng, P)
        else:
            add_connection(store, 0, registry, rng, P)
    added = 0
    while free_pairs(store, 0, False).any():
        assert free_list(store, 0, False) == valid_new_pairs(get_genome(store, 0))
        assert add_connection(store, 0, registry, rng, P)
        validate_genome(get_genome(store, 0))
        added += 1
    assert added > 0 and not valid_new_pairs(get_genome(store, 0))
    assert not add_connection(store, 0, registry, rng, P)


def test_valid_pairs_of_a_feedforward_genome_exclude_reverse_edges_and_outputs():
    genome, _ = fig17_genome()
    pairs = set(valid_new_pairs(genome))
    assert free_list(store_holding([genome]), 0, False) == valid_new_pairs(genome)
    assert (2, 3) not in pairs  # out of an output
    assert (3, 0) not in pairs and (4, 1) not in pairs  # into an input or bias
    assert (3, 4) in pairs and (4, 3) in pairs  # both directions open while unconnected
    inn = 99
    genome.connections[inn] = ConnectionGene(inn, 3, 4, 1.0)
    assert (4, 3) not in set(valid_new_pairs(genome))
    assert free_list(store_holding([genome]), 0, False) == valid_new_pairs(genome)


def test_recurrent_mode_allows_back_edges_and_self_loops(rng):
    registry = new_registry(first_hidden_id(1, 1))
    genome = initial_genome(1, 1, registry, rng, connected=True, mode="recurrent")
    pairs = free_list(store_holding([genome]), 0, True)
    assert pairs == valid_new_pairs(genome)
    assert (2, 2) in pairs  # output self-loop
    assert all(b not in (0, 1) for _, b in pairs)


def only_input_genes(registry: Registry, rng: np.random.Generator) -> Genome:
    """1 input, 1 output, the single gene 0→2."""
    genome = initial_genome(1, 1, registry, rng, connected=True)
    genome.connections = {k: v for k, v in genome.connections.items() if v.in_node == 0}
    return genome


def test_the_same_split_gives_the_same_node_id_in_every_genome(rng):
    registry = new_registry(first_hidden_id(1, 1))
    genome = only_input_genes(registry, rng)
    store = store_holding([genome, genome])
    assert add_node(store, 0, registry, rng, P) and add_node(store, 1, registry, rng, P)
    a, b = get_genome(store, 0), get_genome(store, 1)
    assert a.hidden_ids == b.hidden_ids == [3]
    assert list(a.connections) == list(b.connections)


def test_a_split_whose_node_id_is_taken_gets_a_fresh_id(rng):
    registry = new_registry(first_hidden_id(1, 1))
    store = store_holding([only_input_genes(registry, rng)])
    add_node(store, 0, registry, rng, P)  # 0->2 disabled, 0->h->2
    genome = get_genome(store, 0)
    (hidden,) = genome.hidden_ids
    old = next(c for c in genome.connections.values() if not c.enabled)
    genome.connections = {old.innovation: old._replace(enabled=True)}  # h kept, unconnected
    store = put_genome(store, 0, genome)
    splits = registry_to_dict(registry)["splits"]
    assert add_node(store, 0, registry, rng, P)  # splits 0->2 again: the registry's id is taken
    assert get_genome(store, 0).hidden_ids == [hidden, hidden + 1]
    assert registry_to_dict(registry)["splits"] == splits  # the fresh id is not recorded


def test_add_node_disables_the_split_gene_and_keeps_the_function_shape(rng):
    genome, registry, store = connected(1, rng)
    weights = {c.in_node: c.weight for c in genome.connections.values()}
    assert add_node(store, 0, registry, rng, P._replace(hidden_activation=1, hidden_response=2.5))
    child = get_genome(store, 0)
    (h,) = child.hidden_ids
    assert child.nodes[h] == NodeGene(h, NodeType.HIDDEN, "tanh", 2.5)
    disabled = [c for c in child.connections.values() if not c.enabled]
    assert len(disabled) == 1
    old = disabled[0]
    assert list(child.connections)[:2] == list(genome.connections)  # disabled in place
    into, out_of = list(child.connections.values())[2:]  # the two new genes, last
    assert (into.in_node, into.out_node, into.weight) == (old.in_node, h, 1.0)
    assert (out_of.in_node, out_of.out_node, out_of.weight) == (
        h,
        old.out_node,
        weights[old.in_node],
    )


def test_remove_connection_removes_the_gene_physically(rng):
    genome, _, store = connected(2, rng)
    assert remove_connection(store, 0, rng)
    kept = get_genome(store, 0).connections
    assert len(kept) == 2
    assert list(kept) == [i for i in genome.connections if i in kept]  # order of the rest kept


def test_remove_node_honours_its_threshold(rng):
    _, registry, store = connected(1, rng)
    add_node(store, 0, registry, rng, P)  # the hidden node has 2 connections
    assert not remove_node(store, 0, rng, 1.0)
    assert remove_node(store, 0, rng, 2.0)
    genome = get_genome(store, 0)
    assert not genome.hidden_ids
    assert all(
        c.in_node in genome.nodes and c.out_node in genome.nodes
        for c in genome.connections.values()
    )


def test_mutate_state_toggles_one_gene_in_place(rng):
    genome, _, store = connected(3, rng)
    assert mutate_state(store, 0, rng)
    after = get_genome(store, 0).connections
    assert list(after) == list(genome.connections)
    changed = [i for i in after if after[i] != genome.connections[i]]
    assert len(changed) == 1 and after[changed[0]].enabled is False


def test_mutate_weight_changes_one_weight_in_place(rng):
    _, _, store = connected(3, rng)
    for perturb in (0.0, 1.0):
        before = get_genome(store, 0).connections
        assert mutate_weight(store, 0, rng, P._replace(perturb_weight_prob=perturb))
        after = get_genome(store, 0).connections
        changed = [i for i in after if after[i] != before[i]]
        assert list(after) == list(before) and len(changed) == 1
        assert after[changed[0]]._replace(weight=0.0) == before[changed[0]]._replace(weight=0.0)


def test_operators_on_an_empty_genome_report_no_change(rng):
    registry = new_registry(first_hidden_id(1, 1))
    store = store_holding([initial_genome(1, 1, registry, rng, connected=False)])
    state = rng.bit_generator.state
    assert not remove_connection(store, 0, rng)
    assert not add_node(store, 0, registry, rng, P)
    assert not remove_node(store, 0, rng, 5.0)
    assert not mutate_state(store, 0, rng)
    assert not mutate_weight(store, 0, rng, P)
    assert rng.bit_generator.state == state  # and draw nothing
    assert int(store.conn_count[0]) == 0 and int(store.node_count[0]) == 3


# -- the compatibility distance (eq. 9) ------------------------------------------------------


def _genome(genes: dict[int, float]) -> Genome:
    nodes = {
        0: NodeGene(0, NodeType.INPUT, "identity"),
        1: NodeGene(1, NodeType.BIAS, "identity"),
        2: NodeGene(2, NodeType.OUTPUT),
    }
    for i in range(3, 20):
        nodes[i] = NodeGene(i, NodeType.HIDDEN)
    return Genome(nodes, {i: ConnectionGene(i, 0, 3 + i, w) for i, w in genes.items()})


def distance(store: GenomeStore, a: int, b: int, c1: float, c2: float, c3: float) -> float:
    """δ of rows a and b, b's weights scattered into a dense array (and cleared after)."""
    dense = np.full(int(store.inn.max()) + 1, np.nan)
    scatter_weights(store, b, dense)
    value = dense_distance(store, a, store, b, dense, c1, c2, c3)
    clear_weights(store, b, dense)
    assert np.isnan(dense).all()
    return value


def test_compatibility_distance_counts_excess_disjoint_and_weight_difference():
    a = _genome({0: 1.0, 1: 2.0, 3: 0.5, 6: 1.0, 7: 1.0})
    b = _genome({0: 1.5, 1: 2.0, 2: 1.0, 4: 1.0})
    store = store_holding([a, b, _genome({})])
    # matching 0, 1 (|Δw| 0.5, 0); disjoint 2, 3, 4 (≤ 4, b's newest); excess 6, 7; N = 5
    expected = (1.0 * 2 + 2.0 * 3) / 5 + 0.5 * (0.5 / 2)
    assert distance(store, 0, 1, 1.0, 2.0, 0.5) == pytest.approx(expected)
    assert distance(store, 0, 0, 1.0, 1.0, 1.0) == 0.0
    assert distance(store, 0, 1, 1, 1, 1) == distance(store, 1, 0, 1, 1, 1)
    assert distance(store, 0, 2, 1.0, 2.0, 0.5) == 1.0  # against an empty genome: all excess
    assert distance(store, 2, 2, 1.0, 2.0, 0.5) == 0.0


@pytest.mark.parametrize("mode", MODES)
def test_dense_distance_is_compatibility_distance_bit_for_bit(mode):
    """Every pair of two runs' genomes: the same float, so δ < t decides the same for any t."""
    for seed in (1, 2):
        genomes, _ = population(seed, mode)
        store = store_holding(genomes)
        for a, ga in enumerate(genomes):
            for b, gb in enumerate(genomes):
                want = compatibility_distance(ga, gb, 1.0, 1.0, 0.4)
                got = distance(store, a, b, 1.0, 1.0, 0.4)
                assert math.copysign(1.0, got) == math.copysign(1.0, want) and got == want


# -- crossover -------------------------------------------------------------------------------


def cross(a: Genome, b: Genome, blend: float) -> Genome:
    """`crossover_row` of a and b into a third row; checked against the reference's child."""
    store = store_holding([a, b], spare=1)
    crossover_row(store, 0, 1, 2, blend, a.mode == "recurrent")
    child = get_genome(store, 2, a.mode)
    assert_same_genome(child, crossover(a, b, blend))
    assert get_genome(store, 0, a.mode) == a and get_genome(store, 1, a.mode) == b
    return child


def test_crossover_blends_matching_weights_and_takes_the_rest_from_the_fitter():
    fit = _genome({0: 1.0, 1: 2.0, 5: 3.0})
    weak = _genome({0: 0.0, 1: 1.0, 2: 4.0})
    fit.fitness, weak.fitness = 0.9, 0.1
    child = cross(weak, fit, 0.7)
    assert child.connections[0].weight == pytest.approx(0.7)
    assert child.connections[1].weight == pytest.approx(0.7 * 2 + 0.3 * 1)
    assert list(child.connections) == [0, 1, 5]
    assert child.fitness is None


def test_crossover_of_equally_fit_parents_takes_disjoint_genes_from_both():
    a = _genome({0: 1.0, 5: 3.0})
    b = _genome({0: 0.0, 2: 4.0})
    a.fitness = b.fitness = 0.5
    assert list(cross(a, b, 0.7).connections) == [0, 5, 2]
    a.fitness = b.fitness = None  # unscored parents count as equally fit (0.0)
    assert list(cross(a, b, 0.7).connections) == [0, 5, 2]


FITNESS = st.sampled_from([None, 0.0, 0.5, 1.0])


@settings(max_examples=80, deadline=None)
@given(
    seed=st.integers(0, 3),
    mode=st.sampled_from(MODES),
    a=st.integers(0, 10),
    b=st.integers(0, 10),
    fitness=st.tuples(FITNESS, FITNESS),
    blend=st.sampled_from([0.0, 0.7, 1.0, 0.123456789]),
)
def test_crossover_row_is_the_reference_crossover_bit_for_bit(seed, mode, a, b, fitness, blend):
    genomes, _ = population(seed, mode)
    ga, gb = genomes[a], genomes[b]
    ga.fitness, gb.fitness = fitness
    cross(ga, gb, blend)


@pytest.mark.parametrize("mode", MODES)
def test_crossover_of_every_pair_of_equal_parents_is_the_references(mode):
    """Equal fitness is the branch that merges both parents' genes (and, feed-forward, drops
    those closing a cycle): every ordered pair of one run."""
    genomes, _ = population(3, mode)
    for ga in genomes:
        for gb in genomes:
            ga.fitness = gb.fitness = 1.0
            cross(ga, gb, 0.7)
