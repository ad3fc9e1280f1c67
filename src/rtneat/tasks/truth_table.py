"""Truth-table tasks defined entirely by data: evolve any boolean function without code."""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product

import numpy as np
from numpy.typing import NDArray

from rtneat.genome.genes import NodeType
from rtneat.genome.genome import Genome
from rtneat.network.activations import ACTIVATION_FUNCTIONS
from rtneat.network.phenotype import Network, compile_genome
from rtneat.network.population import FAST_ACTIVATIONS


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
        """`fitness(compile_genome(genome))` bit for bit, in a fraction of the time.

        Only the output nodes' ancestors are evaluated (no other node changes an output), each
        with the very numpy operations `Network.activate` applies to it — the same gemv over the
        same `(rows, k)` gather in gene order, the same activation call — so every value, and
        the fitness, is identical. Recurrent genomes go through `compile_genome`.
        """
        if genome.mode != "feedforward":
            return self.fitness(compile_genome(genome))
        incoming: dict[int, tuple[list[int], list[float]]] = {}
        for c in genome.connections.values():
            if c.enabled:
                entry = incoming.get(c.out_node)
                if entry is None:
                    incoming[c.out_node] = ([c.in_node], [c.weight])
                else:
                    entry[0].append(c.in_node)
                    entry[1].append(c.weight)
        nodes = genome.nodes
        sources = [n.id for n in nodes.values() if n.type == NodeType.INPUT]
        sources += [n.id for n in nodes.values() if n.type == NodeType.BIAS]
        outputs = [n.id for n in nodes.values() if n.type == NodeType.OUTPUT]
        placed = set(sources)
        order: list[int] = []
        for n in outputs:
            _post_order(n, incoming, placed, order)
        slot = {n: i for i, n in enumerate(sources)}  # inputs then bias, as compile_genome has
        slot.update((n, len(sources) + i) for i, n in enumerate(order))
        values = np.zeros((self.inputs.shape[0], len(slot)))
        values[:, : self.num_inputs] = self.inputs
        values[:, self.num_inputs] = 1.0
        for n in order:
            feeds, weights = incoming.get(n, _NO_INPUTS)
            if len(feeds) == 1:  # a one-term gemv is one rounded product: the same bits
                total = values[:, slot[feeds[0]]] * weights[0]
            else:
                total = values[:, [slot[s] for s in feeds]] @ np.array(weights, dtype=np.float64)
            node = nodes[n]
            if node.response != 1.0:  # `1.0 · x` changes no bit: skipped
                total = node.response * total
            values[:, slot[n]] = _ACTIVATE.get(
                node.activation, ACTIVATION_FUNCTIONS[node.activation]
            )(total)
        actual = values[:, np.array([slot[n] for n in outputs], dtype=np.intp)]
        return fitness_of_outputs(actual, self.outputs)


_NO_INPUTS: tuple[list[int], list[float]] = ([], [])
_ACTIVATE = FAST_ACTIVATIONS  # same operations on the same numbers as ACTIVATION_FUNCTIONS


def _post_order(
    node: int,
    incoming: dict[int, tuple[list[int], list[float]]],
    placed: set[int],
    order: list[int],
) -> None:
    """Append `node` after its not yet placed ancestors (iterative depth-first search)."""
    if node in placed:
        return
    placed.add(node)
    stack = [(node, iter(incoming.get(node, _NO_INPUTS)[0]))]
    while stack:
        current, pending = stack[-1]
        for s in pending:
            if s not in placed:
                placed.add(s)
                stack.append((s, iter(incoming.get(s, _NO_INPUTS)[0])))
                break
        else:
            stack.pop()
            order.append(current)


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
