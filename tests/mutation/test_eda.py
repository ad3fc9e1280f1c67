"""The EDA mutator (SPEC §6, thesis §2.11, §4.4, fig. 19) as shipped (`rtneat.mutation.eda`),
and against the reference `EDAMutator`/`EDAModel`, bit for bit."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import (
    MODES,
    assert_row_invariants,
    assert_same_genome,
    core_registry,
    store_holding,
    weight_bits,
)
from reference.eda import EDAMutator
from reference.innovation import InnovationRegistry
from reference.neat import NEATMutator
from rtneat.config import MutationConfig
from rtneat.errors import ConfigError
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import Run
from rtneat.genome.genes import ConnectionGene
from rtneat.genome.genome import Genome, Mode, first_hidden_id, initial_genome
from rtneat.genome.store import GenomeStore, copy_row, get_genome, reserve, sort_row
from rtneat.io.jsonio import genome_from_dict
from rtneat.mutation.eda import (
    EdaModel,
    eda_mutate_row,
    model_add,
    model_from_dict,
    model_reset,
    model_to_dict,
    new_model,
)

GROWTH = MutationConfig(add_connection_prob=0.6, add_node_prob=0.4, remove_connection_prob=0.2)


@functools.cache
def _grown(seed: int, count: int, mode: Mode, steps: int) -> tuple[tuple[Genome, ...], dict]:
    rng = np.random.default_rng(seed)
    registry = InnovationRegistry(next_node=first_hidden_id(3, 1))
    neat = NEATMutator(GROWTH, registry)
    genomes = []
    for _ in range(count):
        genome = initial_genome(3, 1, registry, rng, connected=True, mode=mode)
        for _ in range(int(rng.integers(steps + 1))):
            neat.mutate(genome, rng)
        genomes.append(genome)
    return tuple(genomes), registry.to_dict()


def grown_genomes(
    seed: int, count: int, mode: Mode = "feedforward", steps: int = 6
) -> tuple[list[Genome], InnovationRegistry]:
    """`count` 3-input genomes of one run, grown apart by the reference NEAT mutation (hidden
    ids differ), and the run's registry; fresh copies on each call."""
    genomes, registry = _grown(seed, count, mode, steps)
    return [g.copy() for g in genomes], InnovationRegistry.from_dict(registry)


def capacity(registry: InnovationRegistry) -> int:
    return registry.next_innovation + 1


def model_of(genomes: list[Genome], size: int, model: EdaModel | None = None) -> EdaModel:
    """`model_add` of each genome in turn (to `model`, or a new one with room for `size`)."""
    model = new_model(size) if model is None else model
    store = store_holding(genomes)
    for row in range(len(genomes)):
        model_add(store, row, model)
    return model


def single_pair_genome(weight: float) -> Genome:
    """Input 0 → output 4 (3 inputs, bias 3, output 4) with one weight (innovation 0)."""
    registry = InnovationRegistry(next_node=5)
    genome = initial_genome(3, 1, registry, np.random.default_rng(0), connected=False)
    inn = registry.connection(0, 4)
    genome.connections[inn] = ConnectionGene(inn, 0, 4, weight, True)
    return genome


def room_for(genomes: list[Genome], model: EdaModel) -> GenomeStore:
    """A store holding `genomes`, each row with room for every gene the model holds."""
    store = store_holding(genomes)
    return reserve(store, int(store.conn_count.max() + model.seen[0]), store.node_capacity)


def test_model_holds_existence_mean_and_deviation_per_innovation():
    genomes, registry = grown_genomes(1, 12)
    model = model_of(genomes, capacity(registry))
    assert model.genomes[0] == 12
    held = {c.innovation for g in genomes for c in g.connections.values()}
    assert {gene[2] for gene in model_to_dict(model)["genes"]} == held
    for i in held:
        weights = [g.connections[i].weight for g in genomes if i in g.connections]
        assert model.count[i] / model.genomes[0] == len(weights) / 12
        assert model.mean[i] == pytest.approx(np.mean(weights), abs=1e-12)
        assert math.sqrt(model.m2[i] / model.count[i]) == pytest.approx(np.std(weights), abs=1e-12)
        pair = next(g.connections[i] for g in genomes if i in g.connections)
        assert (model.src[i], model.dst[i]) == (pair.in_node, pair.out_node)


def test_model_holds_nothing_for_an_innovation_never_seen():
    genomes, registry = grown_genomes(2, 3)
    model = model_of(genomes, capacity(registry) + 5)
    unseen = capacity(registry) + 2
    assert model.count[unseen] == 0
    assert unseen not in [gene[2] for gene in model_to_dict(model)["genes"]]


@pytest.mark.parametrize("mode", MODES)
def test_the_model_is_the_reference_model_bit_for_bit(mode):
    genomes, registry = grown_genomes(3, 20, mode)
    model = model_of(genomes, capacity(registry))
    assert model_to_dict(model) == EDAMutator(power=0.5).build_model(genomes).to_dict()


def test_incremental_model_equals_batch_model():
    genomes, registry = grown_genomes(3, 20)
    batch = model_of(genomes, capacity(registry))
    incremental = model_of(genomes[:7], capacity(registry))
    model_of(genomes[7:15], 0, incremental)
    model_of(genomes[15:], 0, incremental)
    assert model_to_dict(incremental) == model_to_dict(batch)  # bit for bit
    reference = EDAMutator(power=0.5)
    reference.build_model(genomes[:7])
    reference.build_model(genomes[7:], reset=False)
    assert model_to_dict(incremental) == reference.model.to_dict()


def test_reset_discards_the_previous_model():
    genomes, registry = grown_genomes(4, 10)
    model = model_of(genomes[:5], capacity(registry))
    model_reset(model)
    assert model_to_dict(model) == {"genomes": 0, "genes": []}
    model_of(genomes[5:], 0, model)
    assert model_to_dict(model) == model_to_dict(model_of(genomes[5:], capacity(registry)))


def test_model_round_trips_through_its_json_form_exactly():
    genomes, registry = grown_genomes(5, 9)
    model = model_of(genomes, capacity(registry))
    data = model_to_dict(model)
    again = model_from_dict(data, capacity(registry))
    assert model_to_dict(again) == data
    seen = model.order[: model.seen[0]]
    for name in ("count", "mean", "m2", "src", "dst"):
        assert getattr(again, name)[seen].tolist() == getattr(model, name)[seen].tolist()
    assert model_from_dict(data, 1).count.shape[0] >= max(seen) + 1  # room for its genes


@pytest.mark.parametrize("structure", [True, False])
def test_power_zero_leaves_every_weight_bit_for_bit_and_draws_nothing(structure):
    genomes, registry = grown_genomes(6, 10)
    genomes[0].connections[0] = genomes[0].connections[0]._replace(weight=-0.0)
    model = model_of(genomes[1:], capacity(registry))
    store = room_for(genomes, model)
    rng = np.random.default_rng(7)
    state = rng.bit_generator.state
    for row, genome in enumerate(genomes):
        assert not eda_mutate_row(store, row, model, 0.0, structure, False, rng)
        assert_same_genome(get_genome(store, row), genome)
    assert weight_bits(get_genome(store, 0))[0] == int(np.float64(-0.0).view(np.int64))
    assert rng.bit_generator.state == state


def test_empty_model_mutates_nothing():
    genomes, registry = grown_genomes(8, 1)
    store = store_holding(genomes)
    rng = np.random.default_rng(0)
    state = rng.bit_generator.state
    assert not eda_mutate_row(store, 0, new_model(capacity(registry)), 1.0, True, False, rng)
    assert get_genome(store, 0) == genomes[0]
    assert rng.bit_generator.state == state


def samples_of(model: EdaModel, weight: float, power: float, n: int, seed: int) -> np.ndarray:
    """The single gene's weight after `eda_mutate_row` (weights only) of a fresh copy, n times."""
    store = store_holding([single_pair_genome(weight)] * 2)
    rng = np.random.default_rng(seed)
    samples = np.empty(n)
    for k in range(n):
        copy_row(store, 0, store, 1)
        assert eda_mutate_row(store, 1, model, power, False, False, rng)
        samples[k] = store.weight[1, 0]
    return samples


def test_power_one_samples_the_models_mean_and_deviation():
    model = model_of([single_pair_genome(w) for w in (0.5, 0.9, 1.1, 1.3, 1.7)], 1)
    mu, sigma = 1.1, math.sqrt(0.16)  # population deviation of the five weights
    assert model.mean[0] == pytest.approx(mu, abs=1e-12)
    assert math.sqrt(model.m2[0] / model.count[0]) == pytest.approx(sigma, abs=1e-12)
    n = 4000
    samples = samples_of(model, -3.0, 1.0, n, 11)
    # 4 standard errors: the mean's is σ/√n, the deviation's about σ/√(2n).
    assert abs(samples.mean() - mu) < 4 * sigma / math.sqrt(n)
    assert abs(samples.std() - sigma) < 4 * sigma / math.sqrt(2 * n)


def test_power_interpolates_mean_and_deviation_as_in_fig_19():
    """w = 0.2, μ = 0.8, σ = 0.2: power 0.5 draws from N(0.5, 0.1)."""
    model = model_of([single_pair_genome(0.6), single_pair_genome(1.0)], 1)  # μ 0.8, σ 0.2
    n = 4000
    samples = samples_of(model, 0.2, 0.5, n, 12)
    assert abs(samples.mean() - 0.5) < 4 * 0.1 / math.sqrt(n)
    assert abs(samples.std() - 0.1) < 4 * 0.1 / math.sqrt(2 * n)


def test_power_one_adds_certain_pairs_and_removes_pairs_the_model_lacks():
    registry = InnovationRegistry(next_node=5)
    rng = np.random.default_rng(0)
    model_genomes = [initial_genome(3, 1, registry, rng, connected=True) for _ in range(4)]
    for g in model_genomes:  # the model never holds 2 → 4
        del g.connections[registry.connection(2, 4)]
    genome = initial_genome(3, 1, registry, rng, connected=False)
    inn = registry.connection(2, 4)
    genome.connections[inn] = ConnectionGene(inn, 2, 4, 0.3, True)
    model = model_of(model_genomes, capacity(registry))
    store = room_for([genome], model)
    assert eda_mutate_row(store, 0, model, 1.0, True, False, rng)
    sort_row(store, 0)
    mutated = assert_row_invariants(store, 0, core_registry(registry), "feedforward", 5)
    assert mutated.pairs() == {(0, 4), (1, 4), (3, 4)}


def test_never_connects_a_node_the_genome_lacks():
    registry = InnovationRegistry(next_node=5)
    rng = np.random.default_rng(1)
    grown = initial_genome(3, 1, registry, rng, connected=True)
    NEATMutator(MutationConfig(add_node_prob=1.0), registry).mutate(grown, rng)
    hidden = set(grown.hidden_ids)
    assert hidden
    genome = initial_genome(3, 1, registry, rng, connected=True)
    model = model_of([grown], capacity(registry))
    store = room_for([genome], model)
    eda_mutate_row(store, 0, model, 1.0, True, False, rng)
    mutated = get_genome(store, 0)
    assert set(mutated.nodes) == {0, 1, 2, 3, 4}
    assert all(hidden.isdisjoint(p) for p in mutated.pairs())


def test_power_outside_0_1_is_rejected():
    with pytest.raises(ConfigError, match="eda.power"):
        load_experiment("xor3-eda-10-30", ["eda.power=1.5"])


def model_and_store(
    seed: int, mode: Mode, reset: bool
) -> tuple[list[Genome], EdaModel, EDAMutator, GenomeStore, InnovationRegistry]:
    """Eight genomes; a model of the first four, then (after a reset, or not) of two more, both
    ways; a store holding the eight with room for the model's genes."""
    genomes, registry = grown_genomes(seed, 8, mode)
    reference = EDAMutator(power=0.5)
    reference.build_model(genomes[:4])
    reference.build_model(genomes[4:6], reset=reset)
    model = model_of(genomes[:4], capacity(registry))
    if reset:
        model_reset(model)
    model_of(genomes[4:6], 0, model)
    assert model_to_dict(model) == reference.model.to_dict()
    return genomes, model, reference, room_for(genomes, model), registry


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    power=st.floats(0.0, 1.0),
    mode=st.sampled_from(MODES),
    structure=st.booleans(),
    reset=st.booleans(),
)
def test_eda_mutation_never_breaks_genome_invariants(seed, power, mode, structure, reset):
    genomes, model, _, store, registry = model_and_store(seed % 8, mode, reset)
    marks = core_registry(registry)
    model_genes = {(a, b) for a, b, *_ in model_to_dict(model)["genes"]}
    rng = np.random.default_rng(seed)
    for row, genome in enumerate(genomes):
        for _ in range(3):
            eda_mutate_row(store, row, model, power, structure, mode == "recurrent", rng)
            sort_row(store, row)
            mutated = assert_row_invariants(store, row, marks, mode, 5)
        assert mutated.nodes == genome.nodes  # EDA changes connections only
        assert mutated.pairs() <= genome.pairs() | model_genes  # it adds only model genes
        if not structure:
            assert mutated.pairs() == genome.pairs()


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 7),
    draw_seed=st.integers(0, 2**32 - 1),
    power=st.sampled_from([0.0, 0.25, 0.5, 1.0, 0.3]) | st.floats(0.0, 1.0),
    mode=st.sampled_from(MODES),
    structure=st.booleans(),
    reset=st.booleans(),
)
def test_eda_mutation_equals_the_reference_mutator(seed, draw_seed, power, mode, structure, reset):
    """Every genome mutated three times both ways from the same Generator state: the same
    genes in the same order to the bit, the same report, the same random state after."""
    genomes, model, reference, store, _ = model_and_store(seed, mode, reset)
    reference.power, reference.structure = power, structure
    rng_a, rng_b = np.random.default_rng(draw_seed), np.random.default_rng(draw_seed)
    recurrent = mode == "recurrent"
    for row, genome in enumerate(genomes):
        for _ in range(3):
            applied = reference.mutate(genome, rng_a)
            assert eda_mutate_row(store, row, model, power, structure, recurrent, rng_b) == bool(
                applied
            )
            assert_same_genome(get_genome(store, row, mode), genome)
        assert rng_a.bit_generator.state == rng_b.bit_generator.state
    assert model_to_dict(model) == reference.model.to_dict()  # mutation reads the model only


@pytest.mark.parametrize("mode", MODES)
def test_every_step_of_eda_mutation_is_the_references(mode):
    """Strong powers over every model of eight runs: weights, removals and additions all
    happen, and each as the reference does them."""
    seen: set[str] = set()
    for seed in range(8):
        genomes, model, reference, store, _ = model_and_store(seed, mode, reset=seed % 2 == 0)
        reference.power = 0.9
        rng_a, rng_b = np.random.default_rng(seed), np.random.default_rng(seed)
        for row, genome in enumerate(genomes):
            applied = reference.mutate(genome, rng_a)
            changed = eda_mutate_row(store, row, model, 0.9, True, mode == "recurrent", rng_b)
            assert changed == bool(applied)
            assert_same_genome(get_genome(store, row, mode), genome)
            seen.update(applied)
        assert rng_a.bit_generator.state == rng_b.bit_generator.state
    assert seen == {"eda_weights", "eda_remove_connection", "eda_add_connection"}


def test_eda_passes_during_a_run_keep_every_genome_valid():
    """The `eda` schedule switches the EDA mutator in at every replacement: every genome of
    the run stays valid, and the passes change the run (power 0 is a different run)."""
    overrides = ["population.size=20", "eda.reset=false", "run.stop_fitness=2"]
    runs = []
    for power in ("0.5", "0.0"):
        config = load_experiment("xor3-eda-10-30", [*overrides, f"eda.power={power}"])
        run = Run(config, 3, None)
        run.advance(150)
        assert run.reproductions == 150
        for data in run.genomes:
            genome_from_dict(data)  # validates
        runs.append(run.genomes)
    assert runs[0] != runs[1]
