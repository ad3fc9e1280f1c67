"""Truth-table fitness of a feed-forward genome in plain Python (the oracle of `row_fitness`).

One fixed order of floating-point operations, on both paths (the numba kernel `table_fitness`
and the pure-Python `python_table_fitness`), so a result is the same bits with or without numba
and whichever BLAS the machine has:

- inputs take their row's values (the j-th input node in node order reads column j), bias 1.0;
- every other node is `act(response · total)`, `total` summed from 0.0, left to right over its
  enabled incoming genes in gene order, each term one product `weight · value` (no fused
  multiply-add), activations in float64 with libm `exp`/`tanh` (`SCALAR_ACTIVATIONS`);
- fitness (thesis eq. 13) is `Σ exp(−(expected − output)²)` summed row by row, output by output,
  divided once by rows · outputs.

Node values do not depend on the order nodes are evaluated in, only on each node's sum order, so
the kernel's topological order and the fallback's depth-first one give the same bits.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import NoReturn

from reference.graph import back_edge_innovations
from rtneat.genome.genes import NodeGene, NodeType
from rtneat.genome.genome import Genome
from rtneat.genome.store import ACTIVATION_CODES, NODE_CODES

WRONG_SHAPE = -1.0  # what the kernel returns instead of a fitness (fitness is never negative)
CYCLIC = -2.0


_NODE_ROWS: dict[NodeGene, tuple[float, float, float, float]] = {}


def _node_row(node: NodeGene) -> tuple[float, float, float, float]:
    row = _NODE_ROWS.get(node)
    if row is None:
        if len(_NODE_ROWS) > 100_000:  # node genes are few per run; bound it across many runs
            _NODE_ROWS.clear()
        code = NODE_CODES[node.type], ACTIVATION_CODES[node.activation]
        row = _NODE_ROWS[node] = (node.id, *code, node.response)
    return row


def _sigmoid(z: float) -> float:
    """The logistic function written with exp of a non-positive number (it never overflows)."""
    e = math.exp(-abs(z))
    return 1.0 / (1.0 + e) if z >= 0 else e / (1.0 + e)


SCALAR_ACTIVATIONS: dict[str, Callable[[float], float]] = {
    "sigmoid": _sigmoid,
    "tanh": math.tanh,
    "identity": lambda z: z,
    "relu": lambda z: z if z > 0.0 else 0.0,
    "gauss": lambda z: math.exp(-(z * z)),
}


def python_table_fitness(
    genome: Genome, columns: Sequence[Sequence[float]], expected: Sequence[Sequence[float]]
) -> float:
    """`table_fitness` in plain Python, the same bits: `columns[j]` is input j over the rows,
    `expected[r]` row r's outputs. Only the outputs' ancestors are evaluated (depth-first)."""
    back = back_edge_innovations(genome) if genome.mode == "recurrent" else set()
    incoming: dict[int, list[tuple[int, float]]] = {}
    for c in genome.connections.values():
        if c.enabled and c.innovation not in back:
            incoming.setdefault(c.out_node, []).append((c.in_node, c.weight))
    rows = len(expected)
    values: dict[int, Sequence[float]] = {}
    outputs = []
    inputs = iter(columns)
    for gene in genome.nodes.values():
        if gene.type == NodeType.INPUT:
            column = next(inputs, None)
            if column is None:
                wrong_shape(genome, len(columns), len(expected[0]))
            values[gene.id] = column
        elif gene.type == NodeType.BIAS:
            values[gene.id] = [1.0] * rows
        elif gene.type == NodeType.OUTPUT:
            outputs.append(gene.id)
    if next(inputs, None) is not None or len(outputs) != len(expected[0]):
        wrong_shape(genome, len(columns), len(expected[0]))
    nodes = genome.nodes
    for n in _ancestors_first(outputs, incoming, set(values)):
        feeds = incoming.get(n, [])
        node = nodes[n]
        act, response = SCALAR_ACTIVATIONS[node.activation], node.response
        out = []
        for r in range(rows):
            total = 0.0
            for s, w in feeds:
                total += w * values[s][r]
            out.append(act(response * total))
        values[n] = out
    fitness = 0.0
    for r, row in enumerate(expected):
        for j, want in enumerate(row):
            d = want - values[outputs[j]][r]
            fitness += math.exp(-(d * d))
    return fitness / (rows * len(outputs))


def wrong_shape(genome: Genome, inputs: int, outputs: int) -> NoReturn:
    """Raise the error for a genome whose inputs or outputs do not fit the table."""
    types = [n.type for n in genome.nodes.values()]
    raise ValueError(
        f"the genome has {types.count(NodeType.INPUT)} inputs and {types.count(NodeType.OUTPUT)}"
        f" outputs, the truth table {inputs} and {outputs}"
    )


def _ancestors_first(
    outputs: list[int], incoming: dict[int, list[tuple[int, float]]], placed: set[int]
) -> list[int]:
    """The outputs and their not yet placed ancestors, each after its inputs (iterative DFS)."""
    order: list[int] = []
    for node in outputs:
        if node in placed:
            continue
        placed.add(node)
        stack = [(node, iter(incoming.get(node, ())))]
        while stack:
            current, feeds = stack[-1]
            for s, _ in feeds:
                if s not in placed:
                    placed.add(s)
                    stack.append((s, iter(incoming.get(s, ()))))
                    break
            else:
                stack.pop()
                order.append(current)
    return order
