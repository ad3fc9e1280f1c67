"""Truth-table tasks defined entirely by data: evolve any boolean function without code."""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import product
from typing import NoReturn

import numpy as np
from numpy.typing import NDArray

from rtneat.errors import InvalidGenomeError
from rtneat.evolution.core import Core
from rtneat.genome.genes import NodeType
from rtneat.genome.genome import Genome
from rtneat.genome.store import GenomeStore, new_store, put_genome
from rtneat.jit import jit
from rtneat.network.layout import row_layout
from rtneat.network.network import Network, node_values
from rtneat.structs import Struct, struct
from rtneat.tasks.steady_state import halted, score, scored

WRONG_SHAPE = -1.0  # what `row_fitness` returns instead of a fitness (fitness is never negative)
CYCLIC = -2.0


@dataclass(frozen=True)
class TruthTable:
    inputs: NDArray[np.float64]  # [rows, k]
    outputs: NDArray[np.float64]  # [rows, m]

    @classmethod
    def from_rows(cls, inputs: list[list[float]], outputs: list[list[float]]) -> TruthTable:
        return cls(np.array(inputs, dtype=np.float64), np.array(outputs, dtype=np.float64))

    @property
    def num_inputs(self) -> int:
        return int(self.inputs.shape[1])

    @property
    def num_outputs(self) -> int:
        return int(self.outputs.shape[1])

    def fitness(self, network: Network) -> float:
        """Mean over rows (and outputs) of exp(−(expected − output)²) (thesis eq. 13), in (0, 1]."""
        return fitness_of_outputs(network.activate(self.inputs), self.outputs)

    def genome_fitness(self, genome: Genome) -> float:
        """Eq. 13 of a genome, as the core scores it (`row_fitness`: one fixed order of
        operations, the same bits on any BLAS), feed-forward or recurrent."""
        store = put_genome(new_store(1, 1, 1), 0, genome)
        recurrent = genome.mode == "recurrent"
        value = float(row_fitness(store, 0, self.inputs, self.outputs, recurrent))
        if value == WRONG_SHAPE:
            wrong_shape(genome, self.num_inputs, self.num_outputs)
        if value == CYCLIC:
            raise InvalidGenomeError("feed-forward genome has a cycle among its enabled genes")
        return value


def fitness_of_outputs(actual: NDArray[np.float64], expected: NDArray[np.float64]) -> float:
    """Eq. 13 on already computed outputs.

    `np.mean` bit for bit (the same pairwise `add.reduce`, then one division by the count),
    without its per-call overhead.
    """
    terms = np.exp(-((expected - actual) ** 2))
    return float(np.add.reduce(terms, axis=None)) / terms.size


def parity_one_hot(num_inputs: int) -> tuple[list[list[float]], list[list[float]]]:
    """The thesis's n-input XOR (table 1): output 1 only when exactly one input is 1."""
    rows = [list(map(float, bits)) for bits in product((0, 1), repeat=num_inputs)]
    return rows, [[1.0 if sum(r) == 1 else 0.0] for r in rows]


def wrong_shape(genome: Genome, inputs: int, outputs: int) -> NoReturn:
    """Raise the error for a genome whose inputs or outputs do not fit the table."""
    types = [n.type for n in genome.nodes.values()]
    raise ValueError(
        f"the genome has {types.count(NodeType.INPUT)} inputs and {types.count(NodeType.OUTPUT)}"
        f" outputs, the truth table {inputs} and {outputs}"
    )


@jit
def row_fitness(store: GenomeStore, row: int, inputs: np.ndarray, expected: np.ndarray,
                recurrent: bool) -> float:  # fmt: skip
    """Eq. 13 of the genome in `row` on `inputs[rows, k]` against `expected[rows, m]`, in one
    fixed order of floating-point operations:

    - the network's values as `network.network.node_values` computes them (inputs by column,
      bias 1.0, each node `act(response · total)` summed left to right over its enabled
      incoming genes in gene order, no fused multiply-add, libm `exp`/`tanh`);
    - fitness is `Σ exp(−(expected − output)²)` summed row by row, output by output in node
      order, divided once by rows · outputs.

    Node values do not depend on the order nodes are evaluated in, only on each node's sum
    order. A recurrent genome's back edges read the previous step, all zeros since every row
    is its own episode: they add nothing (the network is its acyclic forward part).
    Returns WRONG_SHAPE if the genome's input count is not k or its output count not m,
    CYCLIC if its enabled genes form a cycle (never for a recurrent genome).
    """
    net = row_layout(store, row, recurrent)
    outputs = net.output_nodes
    if net.input_nodes.shape[0] != inputs.shape[1] or outputs.shape[0] != expected.shape[1]:
        return WRONG_SHAPE
    if net.cyclic:
        return CYCLIC
    values = node_values(net, inputs, inputs, False)
    fitness = 0.0
    for r in range(inputs.shape[0]):
        for j in range(outputs.shape[0]):
            d = expected[r, j] - values[r, outputs[j]]
            fitness += math.exp(-(d * d))
    return fitness / (inputs.shape[0] * expected.shape[1])


# -- the truth table as a steady-state task of the core ---------------------------------------


@struct
class Table(Struct):
    """A truth table as compiled code reads it: `inputs[rows, k]`, `expected[rows, m]`."""

    inputs: np.ndarray
    expected: np.ndarray


@score.register(Table)
@jit(inline=True)
def _score_table(core: Core, slot: int, table: Table) -> bool:
    """Eq. 13 of the slot's genome into the agent's fitness; False if it cannot be scored."""
    value = row_fitness(core.pop, slot, table.inputs, table.expected, core.params.recurrent)
    return scored(core, slot, value)


@halted.register(Table)
@jit(inline=True)
def _table_never_halts(task: Table) -> bool:
    return False
