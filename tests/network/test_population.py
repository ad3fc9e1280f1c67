"""Whole-population evaluation agrees with each genome's `Network`, agent by agent, and in float32
with float32 scalar arithmetic over the same layout, bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import TABLE_2
from reference.innovation import InnovationRegistry
from reference.neat import NEATMutator
from rtneat.genome import ACTIVATIONS, Genome, initial_genome
from rtneat.genome.genes import ConnectionGene
from rtneat.genome.genome import Mode, first_hidden_id
from rtneat.genome.store import get_genome, store_of
from rtneat.network import Network, PopulationNetwork, genome_layout, population_step
from rtneat.network import population as population_module
from rtneat.network.activations import RECURRENT_BOUND, activate, sigmoid32

INPUTS, OUTPUTS = 3, 2
# A recurrent `Network` adds a node's back edges to its sum one by one, the population sums them
# apart first, so outputs agree to rounding: relative for the large sums identity and relu
# nodes can reach.
TOLERANCE = 1e-12
# Table 2's weights (rtneat's defaults take larger steps, whose recurrent sums outgrow TOLERANCE).
GROWTH = dataclasses.replace(
    TABLE_2,
    add_connection_prob=0.6,
    remove_connection_prob=0.1,
    add_node_prob=0.3,
    mutate_state_prob=0.1,
    mutate_weight_prob=0.8,
)


class GenomeSource:
    """Random genomes grown by the NEAT mutator, with mixed activations and responses."""

    def __init__(
        self, mode: Mode, rng: np.random.Generator, activations: tuple[str, ...] = ACTIVATIONS
    ) -> None:
        self.mode = mode
        self.rng = rng
        self.activations = activations
        self.registry = InnovationRegistry(next_node=first_hidden_id(INPUTS, OUTPUTS))

    def genome(self) -> Genome:
        rng = self.rng
        activation = str(rng.choice(self.activations))
        genome = initial_genome(
            INPUTS,
            OUTPUTS,
            self.registry,
            rng,
            connected=bool(rng.random() < 0.8),
            activation=activation,
            response=float(rng.choice([1.0, 0.5, 4.9])),
            mode=self.mode,
        )
        mutator = NEATMutator(
            GROWTH,
            self.registry,
            hidden_activation=str(rng.choice(self.activations)),
            hidden_response=float(rng.choice([1.0, 2.0])),
        )
        for _ in range(int(rng.integers(0, 40))):
            mutator.mutate(genome, rng)
        return genome


class Reference:
    """Each genome's `Network` run agent by agent, keeping each agent's state."""

    def __init__(self, genomes: list[Genome]) -> None:
        self.networks = [Network.from_genome(g) for g in genomes]

    def swap(self, slot: int, genome: Genome) -> None:
        self.networks[slot] = Network.from_genome(genome)

    def reset(self, slot: int) -> None:
        self.networks[slot].reset()

    def activate(self, inputs: np.ndarray) -> np.ndarray:
        return np.array([n.activate(inputs[i : i + 1])[0] for i, n in enumerate(self.networks)])


class Float32Reference:
    """The same layouts in float32 scalar arithmetic, as the float32 kernel computes them: each
    node sums `w·value` left to right in gene order (forward, then back edges summed apart and
    added), times its response, then `sigmoid32`, or another activation in float64, rounded."""

    def __init__(self, genomes: list[Genome]) -> None:
        self.layouts = [genome_layout(g) for g in genomes]
        self.recurrent = [g.mode == "recurrent" for g in genomes]
        self.states: list[np.ndarray | None] = [None] * len(genomes)

    def swap(self, slot: int, genome: Genome) -> None:
        self.layouts[slot] = genome_layout(genome)
        self.states[slot] = None

    def activate(self, inputs: np.ndarray) -> np.ndarray:
        f32 = np.float32
        rows = []
        for i, net in enumerate(self.layouts):
            values = np.zeros(len(net.activation), dtype=f32)
            values[net.input_nodes] = inputs[i]
            values[net.bias_nodes] = 1.0
            state = self.states[i]
            previous = np.zeros_like(values) if state is None else state
            for n in net.order.tolist():
                total = f32(0.0)
                for j in range(net.in_start[n], net.in_start[n + 1]):
                    total = total + f32(net.weight[j]) * values[net.src[j]]
                if self.recurrent[i] and net.back_start[n + 1] > net.back_start[n]:
                    delayed = f32(0.0)
                    for j in range(net.back_start[n], net.back_start[n + 1]):
                        delayed = delayed + f32(net.back_weight[j]) * previous[net.back_src[j]]
                    total = total + delayed
                z = f32(net.response[n]) * total
                if net.activation[n] == 0:  # sigmoid
                    y, scale = np.empty(1, f32), np.empty(1, f32)
                    sigmoid32(np.array([z]), y, scale, scale.view(np.int32))
                    values[n] = y[0]
                else:
                    values[n] = activate(int(net.activation[n]), float(z))
                if self.recurrent[i]:
                    bound = f32(RECURRENT_BOUND)
                    values[n] = min(max(values[n], -bound), bound)
            if self.recurrent[i]:
                self.states[i] = values
            rows.append(values[net.output_nodes])
        return np.array(rows, dtype=f32)


def _random_swaps(
    source: GenomeSource, population: PopulationNetwork, *references: Reference
) -> None:
    """Swap fresh genomes into 0 to 3 random slots, the same in the population and references."""
    for _ in range(int(source.rng.integers(0, 4))):
        slot = int(source.rng.integers(population.num_agents))
        genome = source.genome()
        population.set_genome(slot, genome)
        for reference in references:
            reference.swap(slot, genome)


def _assert_agrees(population: PopulationNetwork, reference: Reference, inputs: np.ndarray) -> None:
    got = population.activate(inputs)
    want = reference.activate(inputs)
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=TOLERANCE, atol=TOLERANCE)


@pytest.mark.parametrize("mode", ["feedforward", "recurrent"])
@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), agents=st.integers(1, 12))
def test_population_matches_single_genome_evaluator(mode: Mode, seed: int, agents: int) -> None:
    rng = np.random.default_rng(seed)
    source = GenomeSource(mode, rng)
    genomes = [source.genome() for _ in range(agents)]
    population = PopulationNetwork.from_genomes(genomes)
    reference = Reference(genomes)
    for _ in range(4):  # several steps: recurrent state carries over
        _assert_agrees(population, reference, rng.normal(0.0, 2.0, size=(agents, INPUTS)))


@pytest.mark.parametrize("mode", ["feedforward", "recurrent"])
def test_population_matches_after_many_random_swaps(mode: Mode) -> None:
    rng = np.random.default_rng(7)
    source = GenomeSource(mode, rng)
    agents = 16
    genomes = [source.genome() for _ in range(agents)]
    population = PopulationNetwork.from_genomes(genomes)
    reference = Reference(genomes)
    for _ in range(150):
        _random_swaps(source, population, reference)
        _assert_agrees(population, reference, rng.normal(0.0, 2.0, size=(agents, INPUTS)))


def test_reset_zeroes_only_that_agents_state() -> None:
    rng = np.random.default_rng(3)
    source = GenomeSource("recurrent", rng)
    genomes = [source.genome() for _ in range(6)]
    population = PopulationNetwork.from_genomes(genomes)
    reference = Reference(genomes)
    for _ in range(3):
        _assert_agrees(population, reference, rng.normal(size=(6, INPUTS)))
    population.reset(2)
    reference.reset(2)
    for _ in range(3):
        _assert_agrees(population, reference, rng.normal(size=(6, INPUTS)))
    population.reset_all()
    for slot in range(6):
        reference.reset(slot)
    _assert_agrees(population, reference, rng.normal(size=(6, INPUTS)))


def test_float32_population_is_close_to_float64() -> None:
    rng = np.random.default_rng(5)
    source = GenomeSource("feedforward", rng)
    genomes = [source.genome() for _ in range(20)]
    inputs = rng.normal(size=(20, INPUTS))
    wide = PopulationNetwork.from_genomes(genomes).activate(inputs)
    narrow = PopulationNetwork.from_genomes(genomes, dtype=np.float32).activate(inputs)
    assert narrow.dtype == np.float32
    np.testing.assert_allclose(narrow, wide, rtol=1e-4, atol=1e-4)


def test_empty_and_cleared_slots_output_zeros() -> None:
    rng = np.random.default_rng(11)
    source = GenomeSource("feedforward", rng)
    population = PopulationNetwork(3, INPUTS, OUTPUTS)
    genome = source.genome()
    population.set_genome(1, genome)
    inputs = rng.normal(size=(3, INPUTS))
    out = population.activate(inputs)
    assert np.array_equal(out[[0, 2]], np.zeros((2, OUTPUTS)))
    assert np.array_equal(out[1], Network.from_genome(genome).activate(inputs[1]))
    population.clear(1)
    assert np.array_equal(population.activate(inputs), np.zeros((3, OUTPUTS)))
    assert population.num_connections == 0


def test_mismatched_genome_or_inputs_are_rejected() -> None:
    rng = np.random.default_rng(0)
    population = PopulationNetwork(2, INPUTS, OUTPUTS)
    wrong_shape = initial_genome(2, OUTPUTS, InnovationRegistry(5), rng, connected=True)
    with pytest.raises(ValueError, match="inputs"):
        population.set_genome(0, wrong_shape)
    recurrent = GenomeSource("recurrent", rng).genome()
    with pytest.raises(ValueError, match="mode"):
        population.set_genome(0, recurrent)
    with pytest.raises(ValueError, match="shape"):
        population.activate(np.zeros((3, INPUTS)))


def test_tables_and_value_buffer_grow_past_their_first_capacity() -> None:
    rng = np.random.default_rng(13)
    source = GenomeSource("feedforward", rng)
    population = PopulationNetwork(2, INPUTS, OUTPUTS)
    genomes = []
    for slot in range(2):
        genome = source.genome()
        mutator = NEATMutator(GROWTH, source.registry)
        while len(genome.hidden_ids) < 40:  # more hidden cells than the buffer starts with
            mutator.mutate(genome, rng)
        population.set_genome(slot, genome)
        genomes.append(genome)
    _assert_agrees(population, Reference(genomes), rng.normal(size=(2, INPUTS)))


@pytest.mark.parametrize("mode", ["feedforward", "recurrent"])
def test_population_agrees_through_relocations_and_compaction(
    mode: Mode, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Many swaps of growing and shrinking genomes: ranges move, holes get compacted."""
    monkeypatch.setattr(population_module._Region, "slack", 0)  # compact once holes outweigh
    rng = np.random.default_rng(17)
    source = GenomeSource(mode, rng)
    agents = 8
    genomes = [source.genome() for _ in range(agents)]
    population = PopulationNetwork.from_genomes(genomes)
    reference = Reference(genomes)
    for step in range(400):
        for _ in range(int(rng.integers(0, 6))):
            slot = int(rng.integers(agents))
            genome = source.genome()
            population.set_genome(slot, genome)
            reference.swap(slot, genome)
        if step % 37 == 0:
            slot = int(rng.integers(agents))
            population.reset(slot)
            reference.reset(slot)
        if step % 50 == 49:  # besides the automatic compactions once holes outweigh live cells
            population.compact()
        _assert_agrees(population, reference, rng.normal(0.0, 2.0, size=(agents, INPUTS)))
    assert population.compactions > 0


@pytest.mark.parametrize("mode", ["feedforward", "recurrent"])
def test_float32_kernel_is_exactly_float32_arithmetic_through_many_swaps(mode: Mode) -> None:
    """The float32 path (the game's) is plain float32 arithmetic with `sigmoid32` (the other
    activations in float64, rounded), bit for bit."""
    rng = np.random.default_rng(23)
    source = GenomeSource(mode, rng)
    agents = 12
    genomes = [source.genome() for _ in range(agents)]
    population = PopulationNetwork.from_genomes(genomes, dtype=np.float32)
    reference = Float32Reference(genomes)
    wide = Reference(genomes)
    for _ in range(60):
        _random_swaps(source, population, reference, wide)
        x = rng.normal(0.0, 2.0, size=(agents, INPUTS))
        got = population.activate(x)
        assert got.dtype == np.float32
        want = reference.activate(x.astype(np.float32))
        assert np.array_equal(got.view(np.int32), want.view(np.int32))
        close = wide.activate(x)
        if mode == "feedforward":  # recurrent relu/identity loops amplify float32 rounding
            np.testing.assert_allclose(got, close, rtol=1e-3, atol=1e-4)


def test_float32_kernel_is_exact_across_blocks_planned_walked_and_replanned(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """More agents than one block of the kernel, and swaps into every block: each block runs its
    plan, walks its swapped agents, and (after a few walked agents here) re-plans."""
    CHUNK = population_step.CHUNK
    monkeypatch.setattr(population_module, "WALKED_SHARE", CHUNK // 3)
    rng = np.random.default_rng(29)
    source = GenomeSource("feedforward", rng, activations=("sigmoid", "identity", "relu"))
    pool = [source.genome() for _ in range(40)]
    agents = CHUNK + 9
    genomes = [pool[i % len(pool)] for i in range(agents)]
    brains = PopulationNetwork.from_genomes(genomes, dtype=np.float32)
    reference = Float32Reference(genomes)
    for _ in range(8):
        for slot in [*rng.integers(CHUNK, size=2), *rng.integers(CHUNK, agents, size=2)]:
            genome = pool[int(rng.integers(len(pool)))]
            brains.set_genome(int(slot), genome)
            reference.swap(int(slot), genome)
        x = rng.normal(0.0, 2.0, size=(agents, INPUTS))
        got = brains.activate(x)
        assert np.array_equal(
            got.view(np.int32), reference.activate(x.astype(np.float32)).view(np.int32)
        )


def test_a_genome_beyond_the_packed_layouts_cell_limit_is_rejected(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Local cells, fan-in and level are stored as uint16: a bigger genome is an error, not a
    silent wraparound (the real limit, 65,535 nodes, is lowered here to keep the test small)."""
    monkeypatch.setattr(population_module, "MAX_CELLS", INPUTS + 1 + OUTPUTS)
    source = GenomeSource("feedforward", np.random.default_rng(1))
    genome = source.genome()
    while not genome.hidden_ids:  # one hidden node is one cell too many
        genome = source.genome()
    with pytest.raises(ValueError, match="packed layout"):
        PopulationNetwork(1, INPUTS, OUTPUTS).set_genome(0, genome)


@pytest.mark.parametrize("mode", ["feedforward", "recurrent"])
@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_set_row_evaluates_bit_for_bit_as_set_genome(mode: Mode, seed: int) -> None:
    """A brain swapped in from a store row is the brain of the genome `get_genome` reads from
    that row: the same outputs, bit for bit, in both dtypes, through swaps and recurrent state."""
    rng = np.random.default_rng(seed)
    source = GenomeSource(mode, rng)
    agents = 6
    store = store_of([source.genome() for _ in range(agents)])
    genomes = [get_genome(store, row, mode) for row in range(agents)]
    for dtype in (np.float64, np.float32):
        by_genome = PopulationNetwork.from_genomes(genomes, dtype=dtype)
        by_row = PopulationNetwork(agents, INPUTS, OUTPUTS, mode=mode, dtype=dtype)
        for slot in range(agents):
            by_row.set_row(slot, store, slot)
        for _ in range(5):
            slot = int(rng.integers(agents))
            child = store_of([source.genome()])
            by_genome.set_genome(slot, get_genome(child, 0, mode))
            by_row.set_row(slot, child, 0)
            x = rng.normal(0.0, 2.0, size=(agents, INPUTS))
            want = by_genome.activate(x)
            got = by_row.activate(x)
            assert np.array_equal(got.view(np.uint8), want.view(np.uint8))


def test_recurrent_state_through_identity_loops_stays_finite() -> None:
    """An identity node on a cycle of gain 2 doubles each step; its value stops at the bound
    instead of overflowing to inf (and then NaN) after 128 steps in float32."""
    rng = np.random.default_rng(31)
    registry = InnovationRegistry(next_node=first_hidden_id(INPUTS, OUTPUTS))
    genome = initial_genome(
        INPUTS, OUTPUTS, registry, rng, connected=True, activation="identity", mode="recurrent"
    )
    out = genome.output_ids[0]
    loop = registry.connection(out, out)
    genome.connections[loop] = ConnectionGene(loop, out, out, 2.0, True)
    for dtype in (np.float32, np.float64):
        brains = PopulationNetwork.from_genomes([genome], dtype=dtype)
        for _ in range(2000):
            y = brains.activate(np.ones((1, INPUTS)))
        assert np.isfinite(y).all()
        assert abs(float(y[0, 0])) == RECURRENT_BOUND
