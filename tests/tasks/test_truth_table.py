"""Truth-table fitness (thesis eq. 13) as the core scores it, `row_fitness`, against the plain
Python oracle `reference.fitness.python_table_fitness`, bit for bit, feed-forward and recurrent;
its back edges against the reference's."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import MODES, population, store_holding
from reference.fitness import python_table_fitness
from reference.graph import back_edge_innovations
from rtneat.errors import InvalidGenomeError
from rtneat.genome import initial_genome, new_registry
from rtneat.genome.genes import ConnectionGene, NodeGene, NodeType
from rtneat.genome.genome import Genome, Mode, first_hidden_id
from rtneat.genome.graph import gene_back_edges
from rtneat.genome.store import GenomeStore
from rtneat.network import Network
from rtneat.tasks.truth_table import (
    CYCLIC,
    WRONG_SHAPE,
    TruthTable,
    parity_one_hot,
    row_fitness,
)


def two_output_parity() -> TruthTable:
    """3-input XOR (table 1) with its complement as a second output."""
    rows, expected = parity_one_hot(3)
    return TruthTable.from_rows(rows, [[e[0], 1.0 - e[0]] for e in expected])


def mixed_genomes(mode: Mode) -> list[Genome]:
    """Mixed activations and responses, disabled genes, dangling nodes, two outputs."""
    genomes: list[Genome] = []
    for seed in range(8):
        genomes += population(seed, mode, outputs=2, count=30, mixed=True)[0]
    return genomes


@pytest.mark.parametrize("mode", MODES)
def test_row_fitness_is_python_table_fitness_bit_for_bit(mode: Mode) -> None:
    table = two_output_parity()
    columns, wanted = table.inputs.T.tolist(), table.outputs.tolist()
    genomes = mixed_genomes(mode)
    store = store_holding(genomes)
    recurrent = mode == "recurrent"
    back = 0
    for row, genome in enumerate(genomes):
        want = python_table_fitness(genome, columns, wanted)
        assert row_fitness(store, row, table.inputs, table.outputs, recurrent) == want
        assert table.genome_fitness(genome) == want
        back += bool(back_edge_innovations(genome))
    assert (back > 0) == recurrent  # recurrent genomes with back edges were among them


def back_edges(store: GenomeStore, row: int) -> np.ndarray:
    """The toolkit's back-edge flags of a store row, one per gene (what `row_fitness` skips)."""
    n = int(store.conn_count[row])
    return gene_back_edges(
        store.inn[row, :n], store.src[row, :n], store.dst[row, :n], store.enabled[row, :n]
    )


@pytest.mark.parametrize("mode", MODES)
def test_back_edges_are_the_references_back_edges(mode: Mode) -> None:
    genomes = mixed_genomes(mode)
    store = store_holding(genomes)
    for row, genome in enumerate(genomes):
        flags = back_edges(store, row).tolist()
        flagged = {
            c.innovation for c, f in zip(genome.connections.values(), flags, strict=True) if f
        }
        if mode == "recurrent":
            assert flagged == back_edge_innovations(genome)
        # Feed-forward genomes are acyclic: nothing is a back edge either way.
        assert mode == "recurrent" or not flagged


def test_a_self_loop_and_a_two_cycle_are_back_edges() -> None:
    registry = new_registry(first_hidden_id(1, 1))
    genome = initial_genome(
        1, 1, registry, np.random.default_rng(0), connected=True, mode="recurrent"
    )
    genome.nodes[3] = NodeGene(3, NodeType.HIDDEN)
    for a, b in ((2, 2), (0, 3), (3, 2), (2, 3)):
        inn = registry.connection(a, b)
        genome.connections[inn] = ConnectionGene(inn, a, b, 0.5)
    store = store_holding([genome])
    flags = dict(zip(genome.connections, back_edges(store, 0).tolist(), strict=True))
    assert [inn for inn, f in flags.items() if f] == [
        registry.connection(2, 2),
        registry.connection(2, 3),
    ]
    assert set(inn for inn, f in flags.items() if f) == back_edge_innovations(genome)


@pytest.mark.parametrize("mode", MODES)
def test_truth_table_genome_fitness_is_the_networks(mode: Mode) -> None:
    """The same numbers as the genome's `Network` (a recurrent network's first step reads
    zeros, which add nothing), summed by `np.mean`'s order: equal to rounding."""
    table = two_output_parity()
    for genome in mixed_genomes(mode)[:120]:
        reference = table.fitness(Network.from_genome(genome))
        assert table.genome_fitness(genome) == pytest.approx(reference, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize(
    ("inputs", "outputs", "message"),
    [
        (2, 1, "the genome has 2 inputs and 1 outputs, the truth table 3 and 1"),
        (3, 2, "the genome has 3 inputs and 2 outputs, the truth table 3 and 1"),
    ],
)
def test_truth_table_refuses_a_genome_of_the_wrong_shape(inputs, outputs, message) -> None:
    rows, expected = parity_one_hot(3)
    table = TruthTable.from_rows(rows, expected)
    rng = np.random.default_rng(0)
    registry = new_registry(first_hidden_id(inputs, outputs))
    genome = initial_genome(inputs, outputs, registry, rng, connected=True)
    with pytest.raises(ValueError, match=message):
        python_table_fitness(genome, table.inputs.T.tolist(), table.outputs.tolist())
    with pytest.raises(ValueError, match=message):
        table.genome_fitness(genome)
    store = store_holding([genome])
    assert row_fitness(store, 0, table.inputs, table.outputs, False) == WRONG_SHAPE


def test_truth_table_kernel_refuses_a_cycle() -> None:
    rows, expected = parity_one_hot(2)
    table = TruthTable.from_rows(rows, expected)
    genome = initial_genome(2, 1, new_registry(4), np.random.default_rng(0), connected=True)
    genome.nodes[4] = NodeGene(4, NodeType.HIDDEN)
    genome.nodes[5] = NodeGene(5, NodeType.HIDDEN)
    genome.connections[10] = ConnectionGene(10, 4, 5, 1.0)
    genome.connections[11] = ConnectionGene(11, 5, 4, 1.0)
    genome.connections[12] = ConnectionGene(12, 5, 3, 1.0)
    with pytest.raises(InvalidGenomeError, match="cycle"):
        table.genome_fitness(genome)
    store = store_holding([genome])
    assert row_fitness(store, 0, table.inputs, table.outputs, False) == CYCLIC
    # The same genes in a recurrent genome: the cycle's closing gene is a back edge.
    genome.mode = "recurrent"
    value = row_fitness(store, 0, table.inputs, table.outputs, True)
    assert value == python_table_fitness(genome, table.inputs.T.tolist(), table.outputs.tolist())
