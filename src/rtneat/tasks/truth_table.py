"""Truth-table tasks defined entirely by data: evolve any boolean function without code."""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product

import numpy as np
from numpy.typing import NDArray

from rtneat.network.phenotype import Network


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


def fitness_of_outputs(actual: NDArray[np.float64], expected: NDArray[np.float64]) -> float:
    """Eq. 13 on already computed outputs."""
    return float(np.mean(np.exp(-((expected - actual) ** 2))))


def parity_one_hot(num_inputs: int) -> tuple[list[list[float]], list[list[float]]]:
    """The thesis's n-input XOR (table 1): output 1 only when exactly one input is 1."""
    rows = [list(map(float, bits)) for bits in product((0, 1), repeat=num_inputs)]
    return rows, [[1.0 if sum(r) == 1 else 0.0] for r in rows]
