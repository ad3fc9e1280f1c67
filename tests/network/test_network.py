"""`rtneat.Network` (network/network.py): a genome's network as a Python fitness sees it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers import MODES, population
from rtneat.genome.genome import Mode
from rtneat.network import Network, PopulationNetwork
from rtneat.tasks.truth_table import TruthTable, parity_one_hot


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 40), mode=st.sampled_from(MODES))
def test_a_network_computes_what_the_population_evaluator_computes(seed: int, mode: Mode) -> None:
    """Bit for bit on a first step (same sums in the same order, from the same layout; the back
    edges read zeros), whatever the genome."""
    genomes, _ = population(seed, mode, mixed=True)
    rows = np.random.default_rng(seed).uniform(-2, 2, size=(5, 3))
    for genome in genomes:
        want = PopulationNetwork.from_genomes([genome] * 5).activate(rows)
        np.testing.assert_array_equal(Network.from_genome(genome).activate(rows), want)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 40), mode=st.sampled_from(MODES))
def test_eq13_from_a_networks_outputs_is_the_truth_table_scorers_bit_for_bit(seed, mode) -> None:
    """A Python fitness sees the numbers the compiled scorer sees: eq. 13 summed in its order
    over `Network.activate`'s outputs equals `row_fitness` exactly."""
    rows, expected = parity_one_hot(3)
    table = TruthTable.from_rows(rows, [[e[0], 1 - e[0]] for e in expected])
    genomes, _ = population(seed, mode)
    for genome in genomes:
        outputs = Network.from_genome(genome).activate(table.inputs)
        total = 0.0
        for r in range(outputs.shape[0]):
            for j in range(outputs.shape[1]):
                d = table.outputs[r, j] - outputs[r, j]
                total += math.exp(-(d * d))
        assert total / outputs.size == table.genome_fitness(genome)


def test_a_recurrent_network_steps_as_the_population_evaluator_does() -> None:
    """Row i carries its own state from call to call, as agent i of a `PopulationNetwork`
    (which sums a node's back edges apart, then adds them: equal to rounding)."""
    genomes, _ = population(3, "recurrent", mixed=True)
    network = Network.from_genome(genomes[2])
    batch = PopulationNetwork.from_genomes([genomes[2]] * 4)
    rng = np.random.default_rng(0)
    for _ in range(6):
        x = rng.uniform(-1, 1, size=(4, 3))
        np.testing.assert_allclose(network.activate(x), batch.activate(x), atol=1e-12)
    network.reset()
    batch.reset_all()
    x = rng.uniform(-1, 1, size=(4, 3))
    np.testing.assert_allclose(network.activate(x), batch.activate(x), atol=1e-12)


def test_one_row_in_gives_one_row_out_and_a_wrong_width_is_refused() -> None:
    genome = population(1)[0][0]
    network = Network.from_genome(genome)
    assert (network.inputs, network.outputs) == (3, 2)
    np.testing.assert_array_equal(
        network.activate([0.5, 0.0, 1.0]), network.activate([[0.5, 0, 1]])[0]
    )
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        network.activate(np.zeros((2, 4)))
    assert isinstance(network, Network)
    assert "3 inputs, 2 outputs" in repr(network)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 40),
    mode=st.sampled_from(MODES),
    at=st.integers(0, 10_000),
    value=st.integers(-(2**40), 2**40),
    float_at=st.integers(0, 10_000),
    number=st.floats(allow_nan=True, allow_infinity=True),
)
def test_a_network_from_a_damaged_code_is_refused_or_runs_never_crashes(
    seed: int, mode: Mode, at: int, value: int, float_at: int, number: float
) -> None:
    """Compiled code reads a code unchecked, so Network checks it: one entry changed anywhere
    gives a ValueError or a network that runs (never a read outside its arrays)."""
    ints, floats = Network.from_genome(population(seed, mode, mixed=True)[0][-1]).code()
    ints[at % len(ints)] = value
    if len(floats):
        floats[float_at % len(floats)] = number
    try:
        net = Network(ints, floats, mode == "recurrent")
    except ValueError:
        return
    rows = np.zeros((2, net.inputs))
    assert net.activate(rows).shape == (2, net.outputs)


def test_a_networks_shape_is_read_only_and_its_code_a_copy() -> None:
    net = Network.from_genome(population(3, "feedforward", mixed=True)[0][-1])
    ints, floats = net.code()
    rebuilt = Network(ints, floats, False)
    ints[:] = -1  # the network holds its own copy
    with pytest.raises(AttributeError):
        rebuilt.inputs = 1  # type: ignore[misc]
    rows = np.zeros((3, net.inputs))
    assert np.array_equal(rebuilt.activate(rows), net.activate(rows))
