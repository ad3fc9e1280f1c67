"""One agent's network as a program for the population kernel: from a `Genome` or a store row.

Both entry points build it from a store row, compiled (a `Genome` is put into a one-row store
first), so a brain swapped in from a `GenomeStore` row evaluates bit for bit as the `Genome` that
`get_genome` reads from that row.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from rtneat.genome import graph
from rtneat.genome.genome import Genome, topological_order
from rtneat.genome.store import BIAS, INPUT, OUTPUT, GenomeStore, new_store, put_genome
from rtneat.jit import jit

MAX_CELLS = 2**16 - 1  # local cells (and so fan-in and level) an agent's program may have

Program = tuple[
    NDArray[np.uint16],  # [count, 4] per evaluated node: local cell, forward, back edges, level
    NDArray[np.int8],  # record_activation code
    NDArray[np.float64],  # record_response
    NDArray[np.uint16],  # source: local index read by each connection
    NDArray[np.float64],  # weight
    int,  # number of local node cells
]

# One connection: innovation, source, target, weight, enabled.
Connection = tuple[int, int, int, float, bool]


def agent_program(genome: Genome) -> Program:
    """`genome`'s program (`kernels.population_step`); `network.phenotype.node_order`'s order."""
    genes, nodes = max(1, len(genome.connections)), max(1, len(genome.nodes))
    store = put_genome(new_store(1, genes, nodes), 0, genome)
    return row_program(store, 0, genome.mode == "recurrent")


def row_program(store: GenomeStore, row: int, recurrent: bool) -> Program:
    """One agent's network in evaluation order, for `kernels.population_step`, from the genome
    in `row` (a brain swap's cost, §2.9 step 6).

    Evaluation order: by depth level, then topological order (a level's nodes never feed each
    other, so any order within a level computes the same numbers). Local cells: inputs, bias,
    outputs (genome order), then hidden nodes in topological order. A node's connections keep the
    genes' order (enabled ones; back edges after forward ones), so each sum adds in the order the
    numpy backend adds in.
    """
    n, m = int(store.conn_count[row]), int(store.node_count[row])
    record, activation, response, source, weight, cells = compiled_program(
        store.node_id[row, :m],
        store.node_type[row, :m],
        store.node_act[row, :m],
        store.node_resp[row, :m],
        store.inn[row, :n],
        store.src[row, :n],
        store.dst[row, :n],
        store.weight[row, :n],
        store.enabled[row, :n],
        recurrent,
    )  # a row's arrays, not the store: typing a NamedTuple of arrays would cost a swap more
    if cells < 0:  # validate_genome rules this out for feed-forward genomes
        raise ValueError("cannot order a cyclic feed-forward genome")
    if cells > MAX_CELLS:  # fan-in and level are below the node count too
        raise ValueError(f"a genome of {cells:,} nodes is beyond the packed layout's {MAX_CELLS:,}")
    return record, activation, response, source, weight, int(cells)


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
        flags = graph.gene_back_edges(inn, src, dst, on.astype(np.bool_))
        back = {c[0] for c, flag in zip(enabled, flags.tolist(), strict=True) if flag}
    forward = sorted((c for c in enabled if c[0] not in back), key=lambda c: c[0])
    order = topological_order(node_ids, [(a, b) for _, a, b, _, _ in forward])
    if order is None:  # validate_genome rules this out for feed-forward genomes
        raise ValueError("cannot order a cyclic feed-forward genome")
    return order, back


@jit
def compiled_program(ids: Any, kinds: Any, acts: Any, responses: Any, inn: Any, src: Any,
                     dst: Any, weights: Any, enabled: Any, recurrent: bool) -> Any:  # fmt: skip
    """`row_program`'s arrays for one genome (its node and gene arrays), compiled: the evaluation order (the
    toolkit's topological order over the enabled forward genes in innovation order, back edges
    by `graph.gene_back_edges`), local cells (inputs, bias, outputs in node order, then hidden
    nodes in that order), each node's depth level, and the nodes stably sorted by level. The
    cell count is -1 when the forward genes hold a cycle."""
    n, m = inn.shape[0], ids.shape[0]
    sp = graph.positions(ids, src)
    dp = graph.positions(ids, dst)
    if recurrent:
        back = graph.gene_back_edges(inn, src, dst, enabled)
    else:
        back = np.zeros(n, dtype=np.bool_)
    fs = np.empty(n, dtype=np.int64)
    fd = np.empty(n, dtype=np.int64)
    forward = 0
    for g in np.argsort(inn):
        if enabled[g] and not back[g]:
            fs[forward], fd[forward] = sp[g], dp[g]
            forward += 1
    order = graph.topological_order(fs[:forward], fd[:forward], m)
    if order.shape[0] < m:
        return (
            np.zeros((0, 4), dtype=np.uint16),
            np.zeros(0, dtype=np.int8),
            np.zeros(0),
            np.zeros(0, dtype=np.uint16),
            np.zeros(0),
            -1,
        )
    local = np.full(m, -1, dtype=np.int64)
    cells = 0
    for kind in (INPUT, BIAS, OUTPUT):
        for k in range(m):
            if kinds[k] == kind:
                local[k] = cells
                cells += 1
    topo = np.empty(m, dtype=np.int64)
    count = 0
    for k in order:
        if kinds[k] != INPUT and kinds[k] != BIAS:
            topo[count] = k
            count += 1
            if local[k] < 0:
                local[k] = cells
                cells += 1
    topo = topo[:count]
    fan_in = np.zeros(m, dtype=np.int64)
    fan_back = np.zeros(m, dtype=np.int64)
    for g in range(n):
        if enabled[g]:
            if back[g]:
                fan_back[dp[g]] += 1
            else:
                fan_in[dp[g]] += 1
    depth = np.zeros(cells, dtype=np.int64)
    for k in topo:
        deepest = 0
        for g in range(n):
            if enabled[g] and not back[g] and dp[g] == k and depth[local[sp[g]]] > deepest:
                deepest = depth[local[sp[g]]]
        depth[local[k]] = deepest + 1
    levels = np.empty(count, dtype=np.int64)
    for i in range(count):
        levels[i] = depth[local[topo[i]]]
    evaluated = topo[np.argsort(levels, kind="mergesort")]
    record = np.empty((count, 4), dtype=np.uint16)
    activation = np.empty(count, dtype=np.int8)
    response = np.empty(count)
    edges = 0
    for k in evaluated:
        edges += fan_in[k] + fan_back[k]
    source = np.empty(edges, dtype=np.uint16)
    weight = np.empty(edges)
    e = 0
    for i in range(count):
        k = evaluated[i]
        record[i, 0], record[i, 1] = local[k], fan_in[k]
        record[i, 2], record[i, 3] = fan_back[k], depth[local[k]]
        activation[i] = acts[k]
        response[i] = responses[k]
        for delayed in (False, True):
            for g in range(n):
                if enabled[g] and back[g] == delayed and dp[g] == k:
                    source[e] = local[sp[g]]
                    weight[e] = weights[g]
                    e += 1
    return record, activation, response, source, weight, cells
