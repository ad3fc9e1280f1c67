"""Property tests: genome invariants hold after any sequence of mutations and crossovers."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rtneat.config import MutationConfig
from rtneat.genome import (
    Genome,
    InnovationRegistry,
    NodeType,
    crossover,
    initial_genome,
    topological_order,
    valid_new_pairs,
    validate_genome,
)
from rtneat.genome.genome import first_hidden_id
from rtneat.mutation.neat import (
    NEATMutator,
    add_connection,
    add_node,
    mutate_state,
    mutate_weight,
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


def assert_invariants(genome: Genome) -> None:
    validate_genome(genome)  # the same check file loading uses
    pairs = [(c.in_node, c.out_node) for c in genome.connections.values()]
    assert len(pairs) == len(set(pairs)), "duplicate node pair"
    for a, b in pairs:
        assert a in genome.nodes and b in genome.nodes, "gene refers to a missing node"
        assert genome.nodes[b].type not in (NodeType.INPUT, NodeType.BIAS), "gene into a source"
        if genome.mode == "feedforward":
            assert genome.nodes[a].type != NodeType.OUTPUT, "gene out of an output"
    if genome.mode == "feedforward":
        assert topological_order(genome.nodes, pairs) is not None, "cycle over all genes"


def apply(op: str, genome: Genome, registry: InnovationRegistry, rng: np.random.Generator) -> None:
    if op == "add_connection":
        add_connection(genome, registry, rng, BUSY)
    elif op == "remove_connection":
        remove_connection(genome, rng)
    elif op == "add_node":
        add_node(genome, registry, rng)
    elif op == "remove_node":
        remove_node(genome, rng, threshold=2)
    elif op == "state":
        mutate_state(genome, rng)
    else:
        mutate_weight(genome, rng, BUSY)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    mode=st.sampled_from(["feedforward", "recurrent"]),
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
    registry = InnovationRegistry(next_node=first_hidden_id(inputs, outputs))
    pool = [
        initial_genome(inputs, outputs, registry, rng, connected=bool(i % 2), mode=mode)
        for i in range(6)
    ]
    for op, index in script:
        genome = pool[index]
        if op == "crossover":
            other = pool[(index + 1) % len(pool)]
            genome.fitness, other.fitness = float(rng.random()), float(rng.choice([0.5, 1.0]))
            pool[index] = crossover(genome, other, 0.7)
        else:
            apply(op, genome, registry, rng)
        assert_invariants(pool[index])
    for genome in pool:
        assert_invariants(genome)


def lineage(seed: int, steps: int, outputs: int = 1, connected: bool = True) -> Iterator[Genome]:
    """One genome mutated `steps` times by the busy mutator, yielded after each mutation."""
    rng = np.random.default_rng(seed)
    registry = InnovationRegistry(next_node=first_hidden_id(3, outputs))
    mutator = NEATMutator(BUSY, registry)
    genome = initial_genome(3, outputs, registry, rng, connected=connected)
    yield genome
    for _ in range(steps):
        mutator.mutate(genome, rng)
        yield genome


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), steps=st.integers(1, 80))
def test_the_mutator_keeps_invariants_over_long_lineages(seed, steps):
    for genome in lineage(seed, steps):
        assert_invariants(genome)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), steps=st.integers(0, 60))
def test_valid_new_pairs_is_every_pair_that_keeps_the_genome_valid(seed, steps):
    """The definition, pair by pair, in its documented order: sources in node order, then targets."""
    *_, genome = lineage(seed, steps, outputs=2, connected=bool(seed % 2))
    nodes = list(genome.nodes.values())
    existing = genome.pairs()
    want = [
        (a.id, b.id)
        for a in nodes
        for b in nodes
        if a.type != NodeType.OUTPUT
        and b.type in (NodeType.HIDDEN, NodeType.OUTPUT)
        and a.id != b.id
        and (a.id, b.id) not in existing
        and topological_order(genome.nodes, [*existing, (a.id, b.id)]) is not None
    ]
    assert valid_new_pairs(genome) == want


def test_crossover_of_equal_parents_drops_genes_that_would_close_a_cycle(rng):
    registry = InnovationRegistry(next_node=first_hidden_id(1, 1))
    base = initial_genome(1, 1, registry, rng, connected=True)  # 0->2, 1->2
    add_node(base, registry, rng)  # splits one of them: h = 3
    a, b = base.copy(), base.copy()
    add_node(a, registry, rng)
    add_node(b, registry, rng)
    hidden = sorted(set(a.hidden_ids) | set(b.hidden_ids))
    # Wire hidden nodes in opposite directions in the two parents.
    x, y = hidden[0], hidden[-1]
    for genome, (src, dst) in ((a, (x, y)), (b, (y, x))):
        if src in genome.nodes and dst in genome.nodes:
            inn = registry.connection(src, dst)
            genome.connections[inn] = genome.connections.get(inn) or type(
                next(iter(genome.connections.values()))
            )(inn, src, dst, 0.5, True)
    a.fitness = b.fitness = 1.0
    child = crossover(a, b, 0.7)
    assert_invariants(child)
