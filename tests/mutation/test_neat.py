"""The NEAT mutator (`rtneat.mutation.neat`) against the reference `NEATMutator`, bit for bit:
the same genome and the same Generator state give the same genes in the same order, the same
registry and the same random state after, feed-forward and recurrent."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import (
    GROWTH,
    MODES,
    assert_same_genome,
    core_registry,
    params_of,
    population,
    reference_registry,
    store_holding,
)
from reference.innovation import InnovationRegistry
from reference.neat import NEATMutator
from rtneat.config import MutationConfig
from rtneat.genome.genes import ConnectionGene, NodeGene, NodeType
from rtneat.genome.genome import Genome, Mode, first_hidden_id, initial_genome
from rtneat.genome.innovation import registry_from_dict, registry_to_dict
from rtneat.genome.store import get_genome
from rtneat.mutation.neat import (
    EACH_GENE,
    OPERATORS,
    WEIGHT_MUTATIONS,
    MutationParams,
    mutate_row,
    mutation_params,
    operator_names,
)


def run_both(
    genome: Genome,
    registry: InnovationRegistry,
    config: MutationConfig,
    seed: int,
    times: int = 1,
    activation: str = "sigmoid",
    response: float = 1.0,
) -> tuple[Genome, InnovationRegistry, list[int]]:
    """Mutate `genome` `times` times both ways (the reference on a copy, `mutate_row` on row 1
    of a store) from equal registries and seeds; check each call's operators, and the genome,
    registry and random state at the end. The mutated genome, the registry, and the gene count
    after each call."""
    mode = genome.mode
    reference, marks = genome.copy(), InnovationRegistry.from_dict(registry.to_dict())
    mutator = NEATMutator(config, marks, activation, response)
    store = store_holding([genome, genome, genome], mutations=times)
    store.conn_count[[0, 2]] = 0  # rows 0 and 2 emptied: they must stay so
    shipped = core_registry(registry)
    params = params_of(config, mode, activation, response)
    rng_a, rng_b = np.random.default_rng(seed), np.random.default_rng(seed)
    sizes = []
    for _ in range(times):
        names = mutator.mutate(reference, rng_a)
        applied = mutate_row(store, 1, shipped, rng_b, params)
        assert operator_names(applied) == names
        sizes.append(int(store.conn_count[1]))
    assert_same_genome(get_genome(store, 1, mode), reference)
    assert store.conn_count[[0, 2]].tolist() == [0, 0]  # the other rows are untouched
    assert registry_to_dict(shipped) == marks.to_dict()
    assert rng_a.bit_generator.state == rng_b.bit_generator.state
    return reference, marks, sizes


def only(**probabilities: float) -> MutationConfig:
    """A config with every operator off (`mutate_weight` too) but the given ones."""
    off = {f"{name}_prob": 0.0 for name in OPERATORS}
    return MutationConfig(**{**off, **{f"{k}_prob": v for k, v in probabilities.items()}})


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 3),
    mode=st.sampled_from(MODES),
    pick=st.integers(0, 10),
    probabilities=st.tuples(*[st.sampled_from([0.0, 0.5, 1.0])] * 6),
    threshold=st.integers(0, 3),
    perturb=st.sampled_from([0.0, 0.9, 1.0]),
    weights=st.sampled_from(["one", "each"]),
    gene_prob=st.sampled_from([0.0, 0.3, 1.0]),
    bound=st.sampled_from([0.0, 0.5, 3.0]),
    draw_seed=st.integers(0, 2**32 - 1),
)
def test_one_mutation_equals_the_reference_mutator(
    seed, mode, pick, probabilities, threshold, perturb, weights, gene_prob, bound, draw_seed
):
    genomes, registry = population(seed, mode)
    config = dataclasses.replace(
        only(**dict(zip(OPERATORS, probabilities, strict=True))),
        remove_node_threshold=threshold,
        perturb_weight_prob=perturb,
        weight_mutation=weights,
        weight_gene_prob=gene_prob,
        weight_bound=bound,
    )
    run_both(genomes[pick], registry, config, draw_seed)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("weights", ["one", "each"])
def test_weight_mutations_with_a_bound_equal_the_reference_over_chains(weights, mode):
    """Per-gene and one-gene weight mutation, new connections and splits, clamped to ±1."""
    genomes, registry = population(8, mode)
    config = dataclasses.replace(
        GROWTH,
        mutate_weight_prob=0.9,
        perturb_weight_prob=0.7,
        perturb_weight_dev=2.0,
        weight_mutation=weights,
        weight_gene_prob=0.5,
        weight_bound=1.0,
    )
    for k, genome in enumerate(genomes[:6]):
        grown, _, _ = run_both(genome, registry, config, seed=k, times=30)
        changed = [
            c
            for c in grown.connections.values()
            if c.innovation not in genome.connections
            or genome.connections[c.innovation].weight != c.weight
        ]
        assert all(-1.0 <= c.weight <= 1.0 for c in changed)


@pytest.mark.parametrize("mode", MODES)
def test_each_gene_mutation_draws_one_uniform_per_gene_and_changes_about_its_share(mode):
    """weight_gene_prob 0 changes nothing (but draws a uniform per gene); 1 changes every gene."""
    genomes, registry = population(9, mode)
    genome = max(genomes, key=lambda g: len(g.connections))
    base = dataclasses.replace(only(mutate_weight=1.0), weight_mutation="each", weight_bound=0.0)
    none, _, _ = run_both(genome, registry, dataclasses.replace(base, weight_gene_prob=0.0), 1)
    assert none == genome
    every, _, _ = run_both(genome, registry, dataclasses.replace(base, weight_gene_prob=1.0), 1)
    assert all(every.connections[i].weight != c.weight for i, c in genome.connections.items())


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("operator", OPERATORS)
def test_each_operator_alone_on_every_genome(operator, mode):
    genomes, registry = population(4, mode)
    changed = 0
    for k, genome in enumerate(genomes):
        config = dataclasses.replace(only(**{operator: 1.0}), remove_node_threshold=3)
        grown, _, _ = run_both(genome, registry, config, seed=k)
        changed += grown != genome
    assert changed > 0  # the operator applied somewhere


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("threshold", [0, 1, 2, 3])
def test_remove_node_thresholds(threshold, mode):
    genomes, registry = population(5, mode)
    config = dataclasses.replace(only(remove_node=1.0), remove_node_threshold=threshold)
    for k, genome in enumerate(genomes):
        run_both(genome, registry, config, seed=100 + k)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("seed", range(2))
def test_long_chains_of_mutations(seed, mode):
    """200 mutations of one row, every operator likely, past 64 nodes (no bit-mask limits)."""
    genomes, registry = population(seed, mode)
    config = dataclasses.replace(GROWTH, add_node_prob=0.6, mutate_state_prob=0.4)
    grown, _, _ = run_both(genomes[seed], registry, config, seed, times=200, activation="relu")
    assert len(grown.nodes) > 64


@pytest.mark.parametrize("mode", MODES)
def test_chains_that_empty_the_genome_and_regrow(mode):
    genomes, registry = population(6, mode)
    config = only(remove_connection=0.9, add_connection=0.3, add_node=0.3, mutate_state=0.5)
    regrown = 0
    for k, genome in enumerate(genomes):
        _, _, sizes = run_both(genome, registry, config, seed=k, times=80)
        regrown += any(a == 0 < b for a, b in zip(sizes, sizes[1:], strict=False))
    assert regrown > 0  # some genome lost every gene and grew again


@pytest.mark.parametrize("mode", MODES)
def test_a_split_the_genome_already_holds_gets_a_fresh_unrecorded_node(mode):
    """Splitting 0→4 again once node 5 (its recorded split) is in the genome: a fresh id."""
    registry = InnovationRegistry(next_node=first_hidden_id(3, 1))
    genome = initial_genome(3, 1, registry, np.random.default_rng(0), connected=False, mode=mode)
    split = registry.split_node(0, 4, genome.nodes)
    genome.nodes[split] = NodeGene(split, NodeType.HIDDEN)
    for a, b, on in ((0, 4, True), (0, split, False), (split, 4, False)):
        inn = registry.connection(a, b)
        genome.connections[inn] = ConnectionGene(inn, a, b, 0.5, on)
    grown, after, _ = run_both(genome, registry, only(add_node=1.0), seed=1, response=2.0)
    assert list(grown.nodes)[-1] == split + 1
    assert after.splits == registry.splits


def test_registry_round_trips_in_insertion_order():
    _, registry = population(0)
    assert registry_to_dict(core_registry(registry)) == registry.to_dict()
    unordered = InnovationRegistry(7, 9, {(5, 2): 8, (0, 3): 1, (2**31 - 1, 0): 4}, {(6, 1): 3})
    assert reference_registry(core_registry(unordered)).to_dict() == unordered.to_dict()
    shipped = registry_from_dict(unordered.to_dict())
    assert shipped.connection(0, 3) == 1 and shipped.connection(2**31 - 1, 0) == 4
    assert shipped.connection(3, 0) == 9  # a new pair: the next innovation
    assert registry_to_dict(shipped)["next_innovation"] == 10


def test_mutation_params_follow_the_config_by_name():
    config = MutationConfig(
        *[0.01 * (k + 1) for k in range(4)],
        5,
        0.06,
        0.07,
        0.08,
        0.09,
        0.1,
        0.11,
        0.7,
        "each",
        0.12,
        0.13,
    )
    params = mutation_params(config, 3, 1.25, True)
    fields = [
        f.name
        for f in dataclasses.fields(MutationConfig)
        if f.name not in ("weight_blend_factor", "weight_mutation")
    ]
    assert params.weight_mutation == WEIGHT_MUTATIONS.index("each") == EACH_GENE
    assert set(MutationParams._fields) == {
        "weight_mutation",
        *fields,
        "hidden_activation",
        "hidden_response",
        "recurrent",
    }
    for name in fields:
        assert getattr(params, name) == getattr(config, name)
    assert (params.hidden_activation, params.hidden_response, params.recurrent) == (3, 1.25, True)
    # Typed once: every probability a float, the code an int, whatever the config held.
    assert type(params.remove_node_threshold) is float and type(params.hidden_activation) is int


def test_operator_names_read_the_bitmask_in_fig_20_order():
    assert operator_names(0) == []
    assert operator_names(0b100101) == ["add_connection", "add_node", "mutate_weight"]
    assert operator_names(2 ** len(OPERATORS) - 1) == list(OPERATORS)


@pytest.mark.parametrize("mode", MODES)
def test_a_whole_population_mutated_in_one_store_equals_the_reference(mode: Mode):
    """Many rows of one store, one run-wide registry and Generator, row after row."""
    genomes, registry = population(7, mode)
    reference = [g.copy() for g in genomes]
    marks = InnovationRegistry.from_dict(registry.to_dict())
    mutator = NEATMutator(GROWTH, marks)
    store = store_holding(genomes, mutations=3)
    shipped, params = core_registry(registry), params_of(GROWTH, mode)
    rng_a, rng_b = np.random.default_rng(9), np.random.default_rng(9)
    for _ in range(3):
        for row, genome in enumerate(reference):
            assert operator_names(mutate_row(store, row, shipped, rng_b, params)) == (
                mutator.mutate(genome, rng_a)
            )
    for row, genome in enumerate(reference):
        assert_same_genome(get_genome(store, row, mode), genome)
    assert registry_to_dict(shipped) == marks.to_dict()
    assert rng_a.random() == rng_b.random()
