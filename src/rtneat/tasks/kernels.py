"""Truth-table fitness of a feed-forward genome in one call, straight from its genes.

One fixed order of floating-point operations, on both paths (the numba kernel `table_fitness`
and the pure-Python `python_table_fitness`), so a result is the same bits with or without numba
and whichever BLAS the machine has:

- inputs take their row's values (the j-th input node in node order reads column j), bias 1.0;
- every other node is `act(response · total)`, `total` summed from 0.0, left to right over its
  enabled incoming genes in gene order, each term one product `weight · value` (no fused
  multiply-add), activations as `network.kernels.activate` (libm `exp`/`tanh`);
- fitness (thesis eq. 13) is `Σ exp(−(expected − output)²)` summed row by row, output by output,
  divided once by rows · outputs.

Node values do not depend on the order nodes are evaluated in, only on each node's sum order, so
the kernel's topological order and the fallback's depth-first one give the same bits.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from itertools import chain
from typing import NoReturn

import numpy as np

from rtneat.genome.genes import NodeGene, NodeType
from rtneat.genome.genome import Genome
from rtneat.genome.rows import ACTIVATION_CODES, NODE_CODES
from rtneat.jit import kernel
from rtneat.network.kernels import activate

WRONG_SHAPE = -1.0  # what the kernel returns instead of a fitness (fitness is never negative)
CYCLIC = -2.0


@kernel("float64(float64[::1], int64, float64[:, :], float64[:, :])", helpers=("activate",))
def table_fitness(
    table: np.ndarray, total_genes: int, inputs: np.ndarray, expected: np.ndarray
) -> float:
    """Eq. 13 of the genome given as `genome_table` (its genes, then its nodes), on
    `inputs[rows, k]` against `expected[rows, m]`.

    Returns WRONG_SHAPE if the genome's input count is not k or its output count not m, CYCLIC if
    its enabled genes form a cycle.
    """
    genes = table[: 5 * total_genes].reshape(total_genes, 5)
    nodes = table[5 * total_genes :].reshape(-1, 4)
    count = nodes.shape[0]
    rows = inputs.shape[0]
    ids = nodes[:, 0].copy()
    by_id = np.argsort(ids)
    sorted_ids = ids[by_id]
    # Enabled genes as local node indices, and each node's incoming genes in gene order (CSR).
    src = np.empty(total_genes, dtype=np.int64)
    dst = np.empty(total_genes, dtype=np.int64)
    weight = np.empty(total_genes, dtype=np.float64)
    edges = 0
    for g in range(total_genes):
        if genes[g, 4] != 0.0:
            src[edges] = by_id[np.searchsorted(sorted_ids, genes[g, 1])]
            dst[edges] = by_id[np.searchsorted(sorted_ids, genes[g, 2])]
            weight[edges] = genes[g, 3]
            edges += 1
    in_start = np.zeros(count + 1, dtype=np.int64)
    out_start = np.zeros(count + 1, dtype=np.int64)
    for e in range(edges):
        in_start[dst[e] + 1] += 1
        out_start[src[e] + 1] += 1
    for n in range(count):
        in_start[n + 1] += in_start[n]
        out_start[n + 1] += out_start[n]
    incoming = np.empty(edges, dtype=np.int64)
    outgoing = np.empty(edges, dtype=np.int64)
    in_fill = in_start[:count].copy()
    out_fill = out_start[:count].copy()
    for e in range(edges):  # stable: a node's incoming genes stay in gene order
        incoming[in_fill[dst[e]]] = e
        in_fill[dst[e]] += 1
        outgoing[out_fill[src[e]]] = dst[e]
        out_fill[src[e]] += 1
    # Kahn's order; sources first take their values.
    values = np.empty((count, rows), dtype=np.float64)
    pending = in_start[1:] - in_start[:count]
    ready = np.empty(count, dtype=np.int64)
    head, tail, column, outputs = 0, 0, 0, 0
    for n in range(count):
        if pending[n] == 0:
            ready[tail] = n
            tail += 1
        if nodes[n, 1] == 0.0:
            if column >= inputs.shape[1]:
                return WRONG_SHAPE
            values[n, :] = inputs[:, column]
            column += 1
        elif nodes[n, 1] == 1.0:
            values[n, :] = 1.0
        elif nodes[n, 1] == 2.0:
            outputs += 1
    if column != inputs.shape[1] or outputs != expected.shape[1]:
        return WRONG_SHAPE
    while head < tail:
        n = ready[head]
        head += 1
        if nodes[n, 1] >= 2.0:
            code = int(nodes[n, 2])
            response = nodes[n, 3]
            for r in range(rows):
                total = 0.0
                for i in range(in_start[n], in_start[n + 1]):
                    e = incoming[i]
                    total += weight[e] * values[src[e], r]
                values[n, r] = activate(code, response * total)
        for i in range(out_start[n], out_start[n + 1]):
            m = outgoing[i]
            pending[m] -= 1
            if pending[m] == 0:
                ready[tail] = m
                tail += 1
    if tail != count:
        return CYCLIC
    fitness = 0.0
    for r in range(rows):
        j = 0
        for n in range(count):
            if nodes[n, 1] == 2.0:
                d = expected[r, j] - values[n, r]
                fitness += math.exp(-(d * d))
                j += 1
    return fitness / (rows * expected.shape[1])


def genome_table(genome: Genome) -> tuple[np.ndarray, int]:
    """The flat array `table_fitness` reads, and its gene count: every gene as
    `(innovation, in, out, weight, enabled)` in gene order, then every node as
    `(id, NODE_CODES type, ACTIVATION_CODES activation, response)` in node order."""
    genes, nodes = genome.connections, genome.nodes
    values = chain(
        chain.from_iterable(genes.values()), chain.from_iterable(map(_node_row, nodes.values()))
    )
    return np.fromiter(values, np.float64, 5 * len(genes) + 4 * len(nodes)), len(genes)


_NODE_ROWS: dict[NodeGene, tuple[float, float, float, float]] = {}


def _node_row(node: NodeGene) -> tuple[float, float, float, float]:
    row = _NODE_ROWS.get(node)
    if row is None:
        if len(_NODE_ROWS) > 100_000:  # node genes are few per run; bound it across many runs
            _NODE_ROWS.clear()
        code = NODE_CODES[node.type], ACTIVATION_CODES[node.activation]
        row = _NODE_ROWS[node] = (node.id, *code, node.response)
    return row


def _scalar(name: str) -> Callable[[float], float]:
    """The activation as a Python scalar function, the kernel's own operations."""
    code = ACTIVATION_CODES[name]
    plain = getattr(activate, "py_func", activate)  # the helper may already be compiled
    return lambda z: plain(code, z)


SCALAR_ACTIVATIONS: dict[str, Callable[[float], float]] = {
    name: _scalar(name) for name in ACTIVATION_CODES
}


def python_table_fitness(
    genome: Genome, columns: Sequence[Sequence[float]], expected: Sequence[Sequence[float]]
) -> float:
    """`table_fitness` in plain Python, the same bits: `columns[j]` is input j over the rows,
    `expected[r]` row r's outputs. Only the outputs' ancestors are evaluated (depth-first)."""
    incoming: dict[int, list[tuple[int, float]]] = {}
    for c in genome.connections.values():
        if c.enabled:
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
