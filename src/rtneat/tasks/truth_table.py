"""Truth-table tasks defined entirely by data: evolve any boolean function without code."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from itertools import product

import numpy as np
from numpy.typing import NDArray

from rtneat.errors import InvalidGenomeError
from rtneat.genome.genome import Genome
from rtneat.network.phenotype import Network, compile_genome
from rtneat.tasks.kernels import (
    CYCLIC,
    WRONG_SHAPE,
    genome_table,
    python_table_fitness,
    table_fitness,
    wrong_shape,
)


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
        """Eq. 13 of a genome in one fixed order of operations (`tasks.kernels`): the same bits
        with or without numba, on any BLAS. Recurrent genomes go through `compile_genome`."""
        if genome.mode != "feedforward":
            return self.fitness(compile_genome(genome))
        compiled = table_fitness.compiled
        if compiled is None:
            return python_table_fitness(genome, self._columns, self._rows)
        value = float(compiled(*genome_table(genome), self.inputs, self.outputs))
        if value == WRONG_SHAPE:
            wrong_shape(genome, self.num_inputs, self.num_outputs)
        if value == CYCLIC:
            raise InvalidGenomeError("feed-forward genome has a cycle among its enabled genes")
        return value

    @cached_property
    def _columns(self) -> list[list[float]]:
        return self.inputs.T.tolist()

    @cached_property
    def _rows(self) -> list[list[float]]:
        return self.outputs.tolist()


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
