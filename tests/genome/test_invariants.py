"""Property tests: genome invariants hold after any sequence of the shipped mutations and
crossovers on rows of a genome store (feed-forward stays acyclic, nothing enters an input or
the bias, no gene leaves a feed-forward output, every mark is the registry's)."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import (
    MODES,
    assert_invariants,
    assert_row_invariants,
    make_room,
    store_holding,
    two_hidden_nodes,
)
from rtneat.config import MutationConfig
from rtneat.genome import (
    ConnectionGene,
    Genome,
    NodeType,
    Registry,
    initial_genome,
    new_registry,
    topological_order,
    valid_new_pairs,
)
from rtneat.genome.crossover import crossover_row
from rtneat.genome.genome import Mode, first_hidden_id
from rtneat.genome.store import GenomeStore, copy_row, get_genome, sort_row
from rtneat.mutation.neat import (
    MutationParams,
    add_connection,
    add_node,
    free_pairs,
    mutate_row,
    mutate_state,
    mutate_weight,
    mutation_params,
    remove_connection,
    remove_node,
)

BUSY = MutationConfig(
    add_connection_prob=0.5,
    remove_connection_prob=0.3,
    add_node_prob=0.4,
    remove_node_prob=0.3,
    remove_node_threshold=2,
    mutate_state_prob=0.3,
    mutate_weight_prob=0.8,
)

OPERATIONS = ("add_connection", "remove_connection", "add_node", "remove_node", "state", "weight")


def busy(mode: Mode) -> MutationParams:
    return mutation_params(BUSY, 0, 1.0, mode == "recurrent")


def apply(
    op: str,
    store: GenomeStore,
    row: int,
    registry: Registry,
    rng: np.random.Generator,
    params: MutationParams,
) -> None:
    if op == "add_connection":
        add_connection(store, row, registry, rng, params)
    elif op == "remove_connection":
        remove_connection(store, row, rng)
    elif op == "add_node":
        add_node(store, row, registry, rng, params)
    elif op == "remove_node":
        remove_node(store, row, rng, 2.0)
    elif op == "state":
        mutate_state(store, row, rng)
    else:
        mutate_weight(store, row, rng, params)
    sort_row(store, row)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    mode=st.sampled_from(MODES),
    inputs=st.integers(1, 4),
    outputs=st.integers(1, 3),
    script=st.lists(
        st.tuples(st.sampled_from(OPERATIONS + ("crossover",)), st.integers(0, 5)), max_size=60
    ),
)
def test_any_sequence_of_mutations_and_crossovers_keeps_every_invariant(
    seed, mode, inputs, outputs, script
):
    rng = np.random.default_rng(seed)
    registry = new_registry(first_hidden_id(inputs, outputs))
    pool = [
        initial_genome(inputs, outputs, registry, rng, connected=bool(i % 2), mode=mode)
        for i in range(6)
    ]
    store = store_holding(pool, spare=1)  # row 6: where crossover children are made
    fixed, params = first_hidden_id(inputs, outputs), busy(mode)
    for op, row in script:
        store = make_room(store)
        if op == "crossover":
            other = (row + 1) % len(pool)
            store.fitness[row], store.fitness[other] = rng.random(), rng.choice([0.5, 1.0])
            crossover_row(store, row, other, 6, 0.7, mode == "recurrent")
            copy_row(store, 6, store, row)
            sort_row(store, row)
        else:
            apply(op, store, row, registry, rng, params)
        assert_row_invariants(store, row, registry, mode, fixed)
    for row in range(len(pool)):
        assert_row_invariants(store, row, registry, mode, fixed)


def lineage(
    seed: int, steps: int, mode: Mode = "feedforward", outputs: int = 1, connected: bool = True
) -> Iterator[tuple[GenomeStore, Registry]]:
    """One genome mutated `steps` times by `mutate_row` with the busy parameters (row 0 of a
    store), yielded with the registry before the first mutation and after each."""
    rng = np.random.default_rng(seed)
    registry = new_registry(first_hidden_id(3, outputs))
    genome = initial_genome(3, outputs, registry, rng, connected=connected, mode=mode)
    store, params = store_holding([genome], mutations=steps), busy(mode)
    yield store, registry
    for _ in range(steps):
        mutate_row(store, 0, registry, rng, params)
        sort_row(store, 0)
        yield store, registry


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), steps=st.integers(1, 80), mode=st.sampled_from(MODES))
def test_the_mutator_keeps_invariants_over_long_lineages(seed, steps, mode):
    for store, registry in lineage(seed, steps, mode):
        assert_row_invariants(store, 0, registry, mode, first_hidden_id(3, 1))


def free_list(store: GenomeStore, row: int, recurrent: bool) -> list[tuple[int, int]]:
    ids = store.node_id[row, : store.node_count[row]].tolist()
    sources, targets = np.nonzero(free_pairs(store, row, recurrent))
    return [(ids[k], ids[b]) for k, b in zip(sources.tolist(), targets.tolist(), strict=True)]


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), steps=st.integers(0, 60), mode=st.sampled_from(MODES))
def test_valid_new_pairs_is_every_pair_that_keeps_the_genome_valid(seed, steps, mode):
    """The definition, pair by pair, in its documented order: sources in node order, then
    targets; `free_pairs` (what add-connection draws from) in row-major order, the same list."""
    *_, (store, _) = lineage(seed, steps, mode, outputs=2, connected=bool(seed % 2))
    genome = get_genome(store, 0, mode)
    nodes = list(genome.nodes.values())
    existing = genome.pairs()
    sources = (NodeType.INPUT, NodeType.BIAS)
    if mode == "recurrent":
        want = [(a.id, b.id) for a in nodes for b in nodes if b.type not in sources]
    else:
        want = [
            (a.id, b.id)
            for a in nodes
            for b in nodes
            if a.type != NodeType.OUTPUT
            and b.type not in sources
            and a.id != b.id
            and topological_order(genome.nodes, [*existing, (a.id, b.id)]) is not None
        ]
    want = [pair for pair in want if pair not in existing]
    assert valid_new_pairs(genome) == want
    assert free_list(store, 0, mode == "recurrent") == want


def wired(registry: Registry, mode: Mode, extra: tuple[int, int]) -> Genome:
    """Input 0, bias 1, output 2, hidden 3 and 4: 0→3→2, 0→4→2 and `extra`; fitness 1."""
    genes = {}
    for a, b in [(0, 3), (3, 2), (0, 4), (4, 2), extra]:
        inn = registry.connection(a, b)
        genes[inn] = ConnectionGene(inn, a, b, 0.5)
    return Genome(two_hidden_nodes(), genes, mode, 1.0)


@pytest.mark.parametrize("mode", MODES)
def test_crossover_of_equal_parents_drops_genes_that_would_close_a_cycle(mode):
    """Parents wiring hidden nodes 3 and 4 in opposite directions: feed-forward, the child
    keeps the first parent's 3→4 and drops the other's 4→3; recurrent, it keeps both."""
    registry = new_registry(5)  # hidden nodes 3 and 4 handed out before
    store = store_holding([wired(registry, mode, (3, 4)), wired(registry, mode, (4, 3))], spare=1)
    crossover_row(store, 0, 1, 2, 0.7, mode == "recurrent")
    sort_row(store, 2)
    child = assert_row_invariants(store, 2, registry, mode, 3)
    assert (3, 4) in child.pairs()
    assert ((4, 3) in child.pairs()) == (mode == "recurrent")
    assert_invariants(child)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    steps=st.integers(1, 60),
    mode=st.sampled_from(MODES),
    bound=st.sampled_from([0.3, 1.0, 4.0]),
    weights=st.sampled_from(["one", "each"]),
    distribution=st.sampled_from(["normal", "uniform"]),
)
def test_a_weight_bound_holds_over_mutations_and_crossovers_from_the_first_genome(
    seed, steps, mode, bound, weights, distribution
):
    """Initial weights, new connections, splits and mutated weights all stay in ±bound, and so
    do crossover children (a blend of two weights within it is within it)."""
    rng = np.random.default_rng(seed)
    registry = new_registry(first_hidden_id(3, 1))
    config = dataclasses.replace(
        BUSY, perturb_weight_dev=3.0, weight_mutation=weights, weight_bound=bound
    )
    params = mutation_params(config, 0, 1.0, mode == "recurrent")
    pool = [
        initial_genome(
            3,
            1,
            registry,
            rng,
            connected=True,
            weight_dev=3.0,
            mode=mode,
            weight_distribution=distribution,
            weight_bound=bound,
        )  # fmt: skip
        for _ in range(2)
    ]
    store = store_holding(pool, spare=1, mutations=steps)
    for step in range(steps):
        row = step % 2
        mutate_row(store, row, registry, rng, params)
        if step % 7 == 6:
            store = make_room(store)
            store.fitness[0], store.fitness[1] = rng.random(), rng.random()
            crossover_row(store, 0, 1, 2, 0.7, mode == "recurrent")
            copy_row(store, 2, store, row)
        for r in range(2):
            weights_now = store.weight[r, : store.conn_count[r]]
            assert np.all(np.abs(weights_now) <= bound)


@pytest.mark.parametrize("dev", [0.5, 2.0])
def test_initial_weights_have_the_configured_spread_under_either_distribution(dev):
    """normal: N(0, σ), the very draws the thesis makes; uniform: within ±√3·σ, whose
    standard deviation is σ too."""
    registry = new_registry(first_hidden_id(400, 5))
    normal = initial_genome(400, 5, registry, np.random.default_rng(3), connected=True,
                            weight_dev=dev)  # fmt: skip
    draws = np.random.default_rng(3).normal(0.0, dev, 401 * 5)
    assert [c.weight for c in normal.connections.values()] == draws.tolist()
    uniform = initial_genome(400, 5, registry, np.random.default_rng(3), connected=True,
                             weight_dev=dev, weight_distribution="uniform")  # fmt: skip
    values = np.array([c.weight for c in uniform.connections.values()])
    assert np.all(np.abs(values) <= np.sqrt(3.0) * dev)
    assert abs(values.std() - dev) < 0.05 * dev
    assert abs(values.mean()) < 0.1 * dev
