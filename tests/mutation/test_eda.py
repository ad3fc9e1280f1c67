"""The EDA mutator (SPEC §6, thesis §2.11, §4.4, fig. 19)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rtneat.config import Config, MutationConfig, PopulationConfig, SpeciationConfig
from rtneat.evolution.protocol import NeatOps
from rtneat.evolution.rtneat import RtNeat
from rtneat.genome.genes import ConnectionGene
from rtneat.genome.genome import Genome, first_hidden_id, initial_genome, validate_genome
from rtneat.genome.innovation import InnovationRegistry
from rtneat.mutation.eda import EDAModel, EDAMutator
from rtneat.mutation.neat import NEATMutator

GROWTH = MutationConfig(add_connection_prob=0.6, add_node_prob=0.4, remove_connection_prob=0.2)


def grown_genomes(seed: int, count: int, mode: str = "feedforward", steps: int = 6) -> list[Genome]:
    """`count` 3-input genomes of one run, grown apart by NEAT mutation (hidden ids differ)."""
    rng = np.random.default_rng(seed)
    registry = InnovationRegistry(next_node=first_hidden_id(3, 1))
    neat = NEATMutator(GROWTH, registry)
    genomes = []
    for _ in range(count):
        genome = initial_genome(3, 1, registry, rng, connected=True, mode=mode)
        for _ in range(int(rng.integers(steps + 1))):
            neat.mutate(genome, rng)
        genomes.append(genome)
    return genomes


def weight_bits(genome: Genome) -> dict[int, int]:
    """Each weight's IEEE-754 bits, so -0.0 and 0.0 differ."""
    return {inn: int(np.float64(c.weight).view(np.int64)) for inn, c in genome.connections.items()}


def single_pair_genome(weight: float) -> Genome:
    """Input 0 → output 4 (3 inputs, bias 3, output 4) with one weight."""
    registry = InnovationRegistry(next_node=5)
    genome = initial_genome(3, 1, registry, np.random.default_rng(0), connected=False)
    inn = registry.connection(0, 4)
    genome.connections[inn] = ConnectionGene(inn, 0, 4, weight, True)
    return genome


def test_model_holds_existence_mean_and_deviation_per_pair():
    genomes = grown_genomes(1, 12)
    model = EDAMutator(power=1.0).build_model(genomes)
    assert model.genomes == 12
    pairs = {p for g in genomes for p in g.pairs()}
    assert set(model.genes) == pairs
    for pair, stats in model.genes.items():
        weights = [
            c.weight
            for g in genomes
            for c in g.connections.values()
            if (c.in_node, c.out_node) == pair
        ]
        assert model.existence(pair) == len(weights) / 12
        assert stats.mean == pytest.approx(np.mean(weights), abs=1e-12)
        assert stats.deviation == pytest.approx(np.std(weights), abs=1e-12)  # ddof 0


def test_model_existence_is_zero_for_a_pair_never_seen():
    model = EDAMutator(power=1.0).build_model(grown_genomes(2, 3))
    assert model.existence((999, 1000)) == 0.0


def test_incremental_model_equals_batch_model():
    genomes = grown_genomes(3, 20)
    batch = EDAMutator(power=0.5)
    batch.build_model(genomes)
    incremental = EDAMutator(power=0.5)
    incremental.build_model(genomes[:7])
    incremental.build_model(genomes[7:15], reset=False)
    incremental.build_model(genomes[15:], reset=False)
    assert incremental.model.to_dict() == batch.model.to_dict()  # bit for bit


def test_reset_discards_the_previous_model():
    genomes = grown_genomes(4, 10)
    eda = EDAMutator(power=0.5)
    eda.build_model(genomes[:5])
    eda.build_model(genomes[5:], reset=True)
    assert eda.model.to_dict() == EDAMutator(power=0.5).build_model(genomes[5:]).to_dict()


def test_model_round_trips_through_its_json_form_exactly():
    model = EDAMutator(power=0.5).build_model(grown_genomes(5, 9))
    assert EDAModel.from_dict(model.to_dict()) == model


@pytest.mark.parametrize("structure", [True, False])
def test_power_zero_leaves_every_weight_bit_for_bit_and_draws_nothing(structure):
    genomes = grown_genomes(6, 10)
    genomes[0].connections[0] = genomes[0].connections[0]._replace(weight=-0.0)
    eda = EDAMutator(power=0.0, structure=structure)
    eda.build_model(genomes[1:])
    rng = np.random.default_rng(7)
    state = rng.bit_generator.state
    for genome in genomes:
        before, bits = genome.copy(), weight_bits(genome)
        assert eda.mutate(genome, rng) == []
        assert genome == before and weight_bits(genome) == bits
    assert rng.bit_generator.state == state


def test_empty_model_mutates_nothing():
    genome = grown_genomes(8, 1)[0]
    before = genome.copy()
    assert EDAMutator(power=1.0).mutate(genome, np.random.default_rng(0)) == []
    assert genome == before


def test_power_one_samples_the_models_mean_and_deviation():
    model_genomes = [single_pair_genome(w) for w in (0.5, 0.9, 1.1, 1.3, 1.7)]
    eda = EDAMutator(power=1.0, structure=False)
    stats = eda.build_model(model_genomes).genes[(0, 4)]
    mu, sigma = 1.1, math.sqrt(0.16)  # population deviation of the five weights
    assert stats.mean == pytest.approx(mu, abs=1e-12)
    assert stats.deviation == pytest.approx(sigma, abs=1e-12)
    rng = np.random.default_rng(11)
    n = 4000
    samples = []
    for _ in range(n):
        genome = single_pair_genome(-3.0)
        eda.mutate(genome, rng)
        samples.append(next(iter(genome.connections.values())).weight)
    samples = np.array(samples)
    # 4 standard errors: the mean's is σ/√n, the deviation's about σ/√(2n).
    assert abs(samples.mean() - mu) < 4 * sigma / math.sqrt(n)
    assert abs(samples.std() - sigma) < 4 * sigma / math.sqrt(2 * n)


def test_power_interpolates_mean_and_deviation_as_in_fig_19():
    """w = 0.2, μ = 0.8, σ = 0.2: power 0.5 draws from N(0.5, 0.1)."""
    model_genomes = [single_pair_genome(0.6), single_pair_genome(1.0)]  # μ 0.8, σ 0.2
    eda = EDAMutator(power=0.5, structure=False)
    eda.build_model(model_genomes)
    rng = np.random.default_rng(12)
    n = 4000
    samples = []
    for _ in range(n):
        genome = single_pair_genome(0.2)
        eda.mutate(genome, rng)
        samples.append(next(iter(genome.connections.values())).weight)
    samples = np.array(samples)
    assert abs(samples.mean() - 0.5) < 4 * 0.1 / math.sqrt(n)
    assert abs(samples.std() - 0.1) < 4 * 0.1 / math.sqrt(2 * n)


def test_power_one_adds_certain_pairs_and_removes_pairs_the_model_lacks():
    registry = InnovationRegistry(next_node=5)
    rng = np.random.default_rng(0)
    model = [initial_genome(3, 1, registry, rng, connected=True) for _ in range(4)]
    for g in model:  # the model never holds 2 → 4
        del g.connections[registry.connection(2, 4)]
    genome = initial_genome(3, 1, registry, rng, connected=False)
    inn = registry.connection(2, 4)
    genome.connections[inn] = ConnectionGene(inn, 2, 4, 0.3, True)
    eda = EDAMutator(power=1.0)
    eda.build_model(model)
    applied = eda.mutate(genome, rng)
    assert genome.pairs() == {(0, 4), (1, 4), (3, 4)}
    assert "eda_add_connection" in applied and "eda_remove_connection" in applied
    validate_genome(genome)


def test_never_connects_a_node_the_genome_lacks():
    registry = InnovationRegistry(next_node=5)
    rng = np.random.default_rng(1)
    grown = initial_genome(3, 1, registry, rng, connected=True)
    NEATMutator(MutationConfig(add_node_prob=1.0), registry).mutate(grown, rng)
    hidden = set(grown.hidden_ids)
    assert hidden
    genome = initial_genome(3, 1, registry, rng, connected=True)
    eda = EDAMutator(power=1.0)
    eda.build_model([grown])
    eda.mutate(genome, rng)
    assert set(genome.nodes) == {0, 1, 2, 3, 4}
    assert all(hidden.isdisjoint(p) for p in genome.pairs())


def test_power_outside_0_1_is_rejected():
    with pytest.raises(ValueError, match="power"):
        EDAMutator(power=1.5)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    power=st.floats(0.0, 1.0),
    mode=st.sampled_from(["feedforward", "recurrent"]),
    structure=st.booleans(),
    reset=st.booleans(),
)
def test_eda_mutation_never_breaks_genome_invariants(seed, power, mode, structure, reset):
    genomes = grown_genomes(seed, 8, mode=mode)
    eda = EDAMutator(power=power, structure=structure)
    eda.build_model(genomes[:4])
    eda.build_model(genomes[4:6], reset=reset)
    rng = np.random.default_rng(seed)
    for genome in genomes:
        nodes, pairs = dict(genome.nodes), genome.pairs()
        for _ in range(3):
            eda.mutate(genome, rng)
            validate_genome(genome)
        assert genome.nodes == nodes  # EDA changes connections only
        assert genome.pairs() <= pairs | set(eda.model.genes)  # it adds only model pairs
        if not structure:
            assert genome.pairs() == pairs


def test_eda_can_be_switched_in_as_the_active_mutator_during_a_run():
    config = Config()
    registry = InnovationRegistry(next_node=5)
    rng = np.random.default_rng(3)
    genomes = [initial_genome(3, 1, registry, rng, connected=True) for _ in range(10)]
    neat = NEATMutator(config.mutation, registry)
    ops = NeatOps(config.speciation, neat, 0.7)
    loop = RtNeat(genomes, ops, PopulationConfig(size=10), SpeciationConfig(), rng, min_lifetime=2)
    for slot in range(10):
        loop.set_fitness(slot, 0.1 + slot / 20)
    for _ in range(5):
        loop.reproduce()
    eda = EDAMutator(power=0.8)
    eda.build_model(loop.genomes)
    ops.mutator = eda
    for _ in range(10):
        replacement = loop.reproduce()
        if replacement is not None:
            loop.set_fitness(replacement.slot, 0.5)
    ops.mutator = neat
    loop.reproduce()
    for genome in loop.genomes:
        validate_genome(genome)
