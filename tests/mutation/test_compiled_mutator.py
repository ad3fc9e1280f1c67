"""The compiled NEAT mutator (`rtneat.mutation.neat`) against `NEATMutator`, bit for bit."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rtneat.config import MutationConfig
from rtneat.genome.crossover import crossover
from rtneat.genome.genes import ConnectionGene, NodeGene, NodeType
from rtneat.genome.genome import Genome, first_hidden_id, initial_genome, validate_genome
from rtneat.genome.innovation import InnovationRegistry
from rtneat.genome.rows import ACTIVATION_CODES, GenomeRows
from rtneat.mutation.neat import NEATMutator

pytest.importorskip("numba", reason="the compiled mutator needs the optional rtneat[fast] extra")

from rtneat.mutation import kernels  # noqa: E402

GROWTH = MutationConfig(
    add_connection_prob=0.7,
    remove_connection_prob=0.2,
    add_node_prob=0.5,
    remove_node_prob=0.2,
    remove_node_threshold=2,
    mutate_state_prob=0.2,
    mutate_weight_prob=0.6,
)


@functools.cache
def population(seed: int) -> tuple[tuple[Genome, ...], InnovationRegistry]:
    """Feed-forward genomes of one run, grown by the Python mutator and crossed over.

    Crossover children of equal-fitness parents take the other parent's nodes last, so hidden
    nodes come in odd orders; connectionless genomes are among them. Callers copy before use.
    """
    rng = np.random.default_rng(seed)
    registry = InnovationRegistry(next_node=first_hidden_id(3, 2))
    mutator = NEATMutator(GROWTH, registry, "tanh", 0.5)
    genomes = [
        initial_genome(3, 2, registry, rng, connected=bool(rng.integers(2))) for _ in range(10)
    ]
    for _ in range(5):
        for genome in genomes:
            for _ in range(int(rng.integers(4))):
                mutator.mutate(genome, rng)
        for k in range(4):
            a, b = (genomes[int(i)] for i in rng.choice(len(genomes), 2, replace=False))
            a.fitness, b.fitness = float(rng.integers(2)), float(rng.integers(2))
            genomes[k] = crossover(a, b, 0.7)
    for genome in genomes:
        genome.fitness = None
        validate_genome(genome)
    return (*genomes, initial_genome(3, 2, registry, rng, connected=False)), registry


def copy_registry(registry: InnovationRegistry) -> InnovationRegistry:
    return InnovationRegistry.from_dict(registry.to_dict())


def assert_same_genome(row_genome: Genome, genome: Genome) -> None:
    """Equal genes in the same dict order, weights equal to the bit (so -0.0 differs from 0.0)."""
    assert row_genome == genome
    assert list(row_genome.nodes.items()) == list(genome.nodes.items())
    assert list(row_genome.connections.items()) == list(genome.connections.items())
    bits = [np.float64(c.weight).view(np.int64) for c in genome.connections.values()]
    row_bits = [np.float64(c.weight).view(np.int64) for c in row_genome.connections.values()]
    assert row_bits == bits


def run_both(
    genome: Genome,
    registry: InnovationRegistry,
    config: MutationConfig,
    seed: int,
    times: int = 1,
    activation: str = "sigmoid",
    response: float = 1.0,
) -> tuple[Genome, InnovationRegistry]:
    """Mutate copies of `genome` `times` times both ways from equal registries and seeds; check
    each call's operators, and the genome, registry and random state at the end."""
    python_genome, python_registry = genome.copy(), copy_registry(registry)
    mutator = NEATMutator(config, python_registry, activation, response)
    genes = len(genome.connections) + kernels.MAX_NEW_GENES * times  # the room mutate_row needs
    rows = GenomeRows(3, genes, len(genome.nodes) + kernels.MAX_NEW_NODES * times)
    rows.put(1, genome)
    arrays = rows.arrays()[:11]  # GenomeRows.arrays() up to fitness
    connections, splits, counters = kernels.registry_to_typed(copy_registry(registry))
    params = kernels.mutation_params(config, ACTIVATION_CODES[activation], response)
    rng_a, rng_b = np.random.default_rng(seed), np.random.default_rng(seed)
    for _ in range(times):
        names = mutator.mutate(python_genome, rng_a)
        applied = kernels.mutate_row(*arrays, 1, connections, splits, counters, rng_b, params)
        assert kernels.operator_names(applied) == names
    assert_same_genome(rows.get(1), python_genome)
    assert rows.conn_count[[0, 2]].tolist() == [0, 0]  # the other rows are untouched
    compiled_registry = kernels.registry_from_typed(connections, splits, counters)
    assert compiled_registry.to_dict() == python_registry.to_dict()
    assert rng_a.bit_generator.state == rng_b.bit_generator.state
    assert rng_a.random() == rng_b.random()
    return python_genome, python_registry


def only(**probabilities: float) -> MutationConfig:
    """A config with every operator off (`mutate_weight` too) but the given ones."""
    off = {f"{name}_prob": 0.0 for name in kernels.OPERATORS}
    return MutationConfig(**{**off, **{f"{k}_prob": v for k, v in probabilities.items()}})


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 3),
    pick=st.integers(0, 10),
    probabilities=st.tuples(*[st.sampled_from([0.0, 0.5, 1.0])] * 6),
    threshold=st.integers(0, 3),
    perturb=st.sampled_from([0.0, 0.9, 1.0]),
    draw_seed=st.integers(0, 2**32 - 1),
)
def test_one_mutation_equals_the_python_mutator(
    seed, pick, probabilities, threshold, perturb, draw_seed
):
    genomes, registry = population(seed)
    config = dataclasses.replace(
        only(**dict(zip(kernels.OPERATORS, probabilities, strict=True))),
        remove_node_threshold=threshold,
        perturb_weight_prob=perturb,
    )
    run_both(genomes[pick], registry, config, draw_seed)


@pytest.mark.parametrize("operator", kernels.OPERATORS)
def test_each_operator_alone_on_every_genome(operator):
    genomes, registry = population(4)
    for k, genome in enumerate(genomes):
        run_both(genome, registry, only(**{operator: 1.0}), seed=k)


@pytest.mark.parametrize("threshold", [0, 1, 2, 3])
def test_remove_node_thresholds(threshold):
    genomes, registry = population(5)
    config = dataclasses.replace(only(remove_node=1.0), remove_node_threshold=threshold)
    for k, genome in enumerate(genomes):
        run_both(genome, registry, config, seed=100 + k)


@pytest.mark.parametrize("seed", range(4))
def test_long_chains_of_mutations(seed):
    """200 mutations of one row, every operator likely, past 64 nodes (no bit-mask limits)."""
    genomes, registry = population(seed)
    config = dataclasses.replace(GROWTH, add_node_prob=0.6, mutate_state_prob=0.4)
    grown, _ = run_both(genomes[seed], registry, config, seed, times=200, activation="relu")
    assert len(grown.nodes) > 64


def test_chains_that_empty_the_genome_and_regrow():
    genomes, registry = population(6)
    config = only(remove_connection=0.9, add_connection=0.3, add_node=0.3, mutate_state=0.5)
    for k, genome in enumerate(genomes[:4]):
        run_both(genome, registry, config, seed=k, times=60)


def test_a_split_the_genome_already_holds_gets_a_fresh_unrecorded_node():
    """Splitting 0→5 again once node 5 (its recorded split) is in the genome: a fresh id."""
    registry = InnovationRegistry(next_node=first_hidden_id(3, 1))
    genome = initial_genome(3, 1, registry, np.random.default_rng(0), connected=False)
    split = registry.split_node(0, 4, genome.nodes)
    genome.nodes[split] = NodeGene(split, NodeType.HIDDEN)
    for a, b, on in ((0, 4, True), (0, split, False), (split, 4, False)):
        inn = registry.connection(a, b)
        genome.connections[inn] = ConnectionGene(inn, a, b, 0.5, on)
    grown, after = run_both(genome, registry, only(add_node=1.0), seed=1, response=2.0)
    assert list(grown.nodes)[-1] == split + 1
    assert after.splits == registry.splits


def test_registry_round_trips_in_insertion_order():
    genomes, registry = population(0)
    connections, splits, counters = kernels.registry_to_typed(registry)
    assert (
        kernels.registry_from_typed(connections, splits, counters).to_dict() == registry.to_dict()
    )
    unordered = InnovationRegistry(7, 9, {(5, 2): 8, (0, 3): 1, (2**31 - 1, 0): 4}, {(6, 1): 3})
    typed = kernels.registry_to_typed(unordered)
    assert kernels.registry_from_typed(*typed).to_dict() == unordered.to_dict()


def test_mutation_params_follow_the_named_layout():
    config = MutationConfig(
        *[0.01 * (k + 1) for k in range(4)], 5, 0.06, 0.07, 0.08, 0.09, 0.1, 0.11
    )
    params = kernels.mutation_params(config, 3, 1.25)
    fields = [f.name for f in dataclasses.fields(MutationConfig) if f.name != "weight_blend_factor"]
    for name in fields:
        assert params[getattr(kernels, name.upper())] == getattr(config, name)
    assert params[kernels.HIDDEN_ACTIVATION] == 3
    assert params[kernels.HIDDEN_RESPONSE] == 1.25
    assert len(params) == kernels.PARAM_COUNT == len(fields) + 2
