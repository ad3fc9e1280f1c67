"""Truth-table tasks defined entirely by data: evolve any boolean function without code."""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import product
from typing import NamedTuple, NoReturn

import numpy as np
from numpy.typing import NDArray

from rtneat.errors import InvalidGenomeError
from rtneat.evolution.core import Core
from rtneat.genome.genes import NodeType
from rtneat.genome.genome import Genome
from rtneat.genome.graph import gene_back_edges, positions, topological_order
from rtneat.genome.store import BIAS, INPUT, OUTPUT, GenomeStore, new_store, put_genome
from rtneat.jit import jit
from rtneat.network.kernels import activate
from rtneat.network.phenotype import Network
from rtneat.tasks.steady_state import score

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
        return fitness_of_outputs(network.evaluate(self.inputs), self.outputs)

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

    - inputs take their row's values (the j-th input node in node order reads column j), bias
      1.0;
    - every other node is `act(response · total)`, `total` summed from 0.0, left to right over
      its enabled incoming genes in gene order, each term one product `weight · value` (no fused
      multiply-add), activations as `network.kernels.activate` (libm `exp`/`tanh`);
    - fitness is `Σ exp(−(expected − output)²)` summed row by row, output by output in node
      order, divided once by rows · outputs.

    Node values do not depend on the order nodes are evaluated in, only on each node's sum
    order. A recurrent genome's back edges (`graph.gene_back_edges`) read the previous step, all zeros
    since every row is its own episode: their terms `weight · 0.0` are ±0.0, and a total summed
    from +0.0 is never −0.0, so they are skipped (the network is its acyclic forward part).
    Returns WRONG_SHAPE if the genome's input count is not k or its output count not m,
    CYCLIC if its enabled genes form a cycle (never for a recurrent genome).
    """
    total_genes, count = store.conn_count[row], store.node_count[row]
    back = (
        gene_back_edges(store.inn[row, :total_genes], store.src[row, :total_genes],
                        store.dst[row, :total_genes], store.enabled[row, :total_genes])
        if recurrent
        else np.zeros(total_genes, dtype=np.bool_)
    )  # fmt: skip
    rows = inputs.shape[0]
    kinds = store.node_type[row, :count]
    ids = store.node_id[row, :count]
    sp = positions(ids, store.src[row, :total_genes])
    dp = positions(ids, store.dst[row, :total_genes])
    # Enabled genes as node positions, and each node's incoming genes in gene order (CSR).
    src = np.empty(total_genes, dtype=np.int64)
    dst = np.empty(total_genes, dtype=np.int64)
    weight = np.empty(total_genes, dtype=np.float64)
    edges = 0
    for g in range(total_genes):
        if store.enabled[row, g] and not back[g]:
            src[edges], dst[edges] = sp[g], dp[g]
            weight[edges] = store.weight[row, g]
            edges += 1
    in_start = np.zeros(count + 1, dtype=np.int64)
    for e in range(edges):
        in_start[dst[e] + 1] += 1
    for n in range(count):
        in_start[n + 1] += in_start[n]
    incoming = np.empty(edges, dtype=np.int64)
    in_fill = in_start[:count].copy()
    for e in range(edges):  # stable: a node's incoming genes stay in gene order
        incoming[in_fill[dst[e]]] = e
        in_fill[dst[e]] += 1
    values = np.empty((count, rows), dtype=np.float64)  # sources take their values first
    column, outputs = 0, 0
    for n in range(count):
        if kinds[n] == INPUT:
            if column >= inputs.shape[1]:
                return WRONG_SHAPE
            values[n, :] = inputs[:, column]
            column += 1
        elif kinds[n] == BIAS:
            values[n, :] = 1.0
        elif kinds[n] == OUTPUT:
            outputs += 1
    if column != inputs.shape[1] or outputs != expected.shape[1]:
        return WRONG_SHAPE
    order = topological_order(src[:edges], dst[:edges], count)
    if order.shape[0] != count:
        return CYCLIC
    for n in order:
        if kinds[n] != INPUT and kinds[n] != BIAS:
            code = store.node_act[row, n]
            response = store.node_resp[row, n]
            for r in range(rows):
                total = 0.0
                for i in range(in_start[n], in_start[n + 1]):
                    e = incoming[i]
                    total += weight[e] * values[src[e], r]
                values[n, r] = activate(code, response * total)
    fitness = 0.0
    for r in range(rows):
        j = 0
        for n in range(count):
            if kinds[n] == OUTPUT:
                d = expected[r, j] - values[n, r]
                fitness += math.exp(-(d * d))
                j += 1
    return fitness / (rows * expected.shape[1])


# -- the truth table as a steady-state task of the core ---------------------------------------


class Table(NamedTuple):
    """A truth table as compiled code reads it: `inputs[rows, k]`, `expected[rows, m]`."""

    inputs: np.ndarray
    expected: np.ndarray


@score.register(Table)
@jit(inline=True)
def _score_table(core: Core, slot: int, table: Table) -> bool:
    """Eq. 13 of the slot's genome into the agent's fitness; False if it cannot be scored."""
    value = row_fitness(core.pop, slot, table.inputs, table.expected, core.params.recurrent)
    if value < 0.0:
        return False
    core.agents.fitness[slot] = value
    core.pop.fitness[slot] = value
    return True
