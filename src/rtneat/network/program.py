"""One agent's network as a program for the population kernel: from a `Genome` or a store row.

Both entry points hand the same plain lists to one builder, so a brain swapped in from a
`GenomeStore` row evaluates bit for bit as the `Genome` that `get_genome` reads from that row.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rtneat.genome.genome import Genome, topological_order
from rtneat.genome.graph import gene_back_edges
from rtneat.genome.store import ACTIVATION_CODES, BIAS, INPUT, NODE_CODES, OUTPUT, GenomeStore

MAX_CELLS = 2**16 - 1  # local cells (and so fan-in and level) an agent's program may have

Program = tuple[
    NDArray[np.uint16],  # [count, 4] per evaluated node: local cell, forward, back edges, level
    NDArray[np.int8],  # record_activation code
    NDArray[np.float64],  # record_response
    NDArray[np.uint16],  # source: local index read by each connection
    NDArray[np.float64],  # weight
    int,  # number of local node cells
]

# One node as the builder reads it: id, type code, activation code, response.
Node = tuple[int, int, int, float]
# One connection: innovation, source, target, weight, enabled.
Connection = tuple[int, int, int, float, bool]


def agent_program(genome: Genome) -> Program:
    """`genome`'s program (`kernels.population_step`); `network.phenotype.node_order`'s order."""
    nodes = [
        (n.id, NODE_CODES[n.type], ACTIVATION_CODES[n.activation], n.response)
        for n in genome.nodes.values()
    ]
    connections = [
        (c.innovation, c.in_node, c.out_node, c.weight, c.enabled)
        for c in genome.connections.values()
    ]
    return build_program(nodes, connections, genome.mode == "recurrent")


def row_program(store: GenomeStore, row: int, recurrent: bool) -> Program:
    """The program of the genome in `row`, equal to `agent_program(get_genome(store, row))`
    without building the `Genome` (a brain swap's cost, §2.9 step 6)."""
    n, m = int(store.conn_count[row]), int(store.node_count[row])
    nodes = list(
        zip(
            store.node_id[row, :m].tolist(),
            store.node_type[row, :m].tolist(),
            store.node_act[row, :m].tolist(),
            store.node_resp[row, :m].tolist(),
            strict=True,
        )
    )
    connections = list(
        zip(
            store.inn[row, :n].tolist(),
            store.src[row, :n].tolist(),
            store.dst[row, :n].tolist(),
            store.weight[row, :n].tolist(),
            store.enabled[row, :n].tolist(),
            strict=True,
        )
    )
    return build_program(nodes, connections, recurrent)


def evaluation_order(
    node_ids: list[int], connections: list[Connection], recurrent: bool
) -> tuple[list[int], set[int]]:
    """Every node in evaluation order, and the innovations of the back edges.

    Feed-forward: a topological order over the enabled genes; there are no back edges.
    Recurrent: enabled genes are taken in innovation order, and a gene that would close a cycle
    among the genes kept so far (a self-loop included) is a back edge, read from the previous
    step (`graph.gene_back_edges`).
    """
    enabled = [c for c in connections if c[4]]
    back: set[int] = set()
    if recurrent and enabled:
        inn, src, dst, _, on = (np.array(column) for column in zip(*enabled, strict=True))
        flags = gene_back_edges(inn, src, dst, on.astype(np.bool_))
        back = {c[0] for c, flag in zip(enabled, flags.tolist(), strict=True) if flag}
    forward = sorted((c for c in enabled if c[0] not in back), key=lambda c: c[0])
    order = topological_order(node_ids, [(a, b) for _, a, b, _, _ in forward])
    if order is None:  # validate_genome rules this out for feed-forward genomes
        raise ValueError("cannot order a cyclic feed-forward genome")
    return order, back


def build_program(nodes: list[Node], connections: list[Connection], recurrent: bool) -> Program:
    """One agent's network in evaluation order, for `kernels.population_step`.

    Evaluation order: by depth level, then topological order (a level's nodes never feed each
    other, so any order within a level computes the same numbers). Local cells: inputs, bias,
    outputs (genome order), then hidden nodes in topological order. A node's connections keep the
    genes' order (enabled ones; back edges after forward ones), so each sum adds in the order the
    numpy backend adds in.
    """
    order, back = evaluation_order([n[0] for n in nodes], connections, recurrent)
    kind = {n[0]: n[1] for n in nodes}
    local = {n[0]: i for i, n in enumerate(x for x in nodes if x[1] == INPUT)}
    local.update((n[0], len(local)) for n in nodes if n[1] == BIAS)
    local.update((n[0], len(local)) for n in nodes if n[1] == OUTPUT)
    topological = [n for n in order if kind[n] not in (INPUT, BIAS)]
    for n in topological:
        if n not in local:
            local[n] = len(local)
    forward: dict[int, list[tuple[int, float]]] = {n: [] for n in topological}
    delayed: dict[int, list[tuple[int, float]]] = {n: [] for n in topological}
    for inn, a, b, w, enabled in connections:
        if enabled:
            target = delayed if inn in back else forward
            target[b].append((local[a], w))
    depth = [0] * len(local)  # depth level by local cell: 1 + the deepest forward source
    for n in topological:
        deepest = 0
        for s, _ in forward[n]:
            if depth[s] > deepest:
                deepest = depth[s]
        depth[local[n]] = deepest + 1
    evaluated = sorted(topological, key=lambda n: depth[local[n]])
    edges: list[tuple[int, float]] = []
    for n in evaluated:
        edges += forward[n]
        edges += delayed[n]
    if len(local) > MAX_CELLS:  # fan-in and level are below the node count too
        raise ValueError(
            f"a genome of {len(local):,} nodes is beyond the packed layout's {MAX_CELLS:,}"
        )
    activation = {n[0]: n[2] for n in nodes}
    response = {n[0]: n[3] for n in nodes}
    return (
        np.array(
            [(local[n], len(forward[n]), len(delayed[n]), depth[local[n]]) for n in evaluated],
            dtype=np.uint16,
        ).reshape(-1, 4),
        np.array([activation[n] for n in evaluated], dtype=np.int8),
        np.array([response[n] for n in evaluated], dtype=np.float64),
        np.array([s for s, _ in edges], dtype=np.uint16),
        np.array([w for _, w in edges], dtype=np.float64),
        len(local),
    )
