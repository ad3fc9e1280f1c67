"""A genome's network laid out for evaluation: the one builder of order, levels and in-edges.

`row_layout(store, row, recurrent)` reads the genome in `row` of a `GenomeStore` (a `Genome` is
put into a one-row store first: `genome_layout`), so a network built from a row evaluates bit for
bit as the `Genome` that `get_genome` reads from it. Everything that evaluates a network reads a
`Layout`: one network on a batch of rows (`network.network`, the truth-table fitness, a user's
`Network`) and the whole population (`network.population_step`).

- Enabled genes only. Recurrent mode: a gene that closes a cycle among the enabled genes taken in
  innovation order (a self-loop included) is a back edge (`graph.gene_back_edges`), read from the
  previous step; the forward genes then always have an order.
- Order: the toolkit's topological order of the forward genes (in gene order), then stably
  sorted by depth level (inputs and bias 0, any other node 1 + its deepest forward source). A
  level's nodes never feed each other, so any order within a level computes the same numbers.
- In-edges: each node's forward genes, and apart its back edges, in gene order: every evaluator
  sums `w · value` left to right in that order, from 0.0, so the sums are the same bits in all.
"""

from __future__ import annotations

import numpy as np

from rtneat.genome.genome import Genome
from rtneat.genome.graph import gene_back_edges, positions, topological_order
from rtneat.genome.store import BIAS, INPUT, OUTPUT, GenomeStore, new_store, put_genome
from rtneat.jit import jit
from rtneat.structs import Struct, struct


@struct
class Layout(Struct):
    """A network over its local nodes 0..count-1 (the row's node order)."""

    order: np.ndarray  # the nodes other than inputs and bias, in evaluation order (by level)
    level: np.ndarray  # per node: depth level (inputs and bias 0)
    in_start: np.ndarray  # node n's forward genes are src/weight[in_start[n]:in_start[n + 1]]
    src: np.ndarray
    weight: np.ndarray
    back_start: np.ndarray  # recurrent: back edges, read from the previous step, likewise
    back_src: np.ndarray
    back_weight: np.ndarray
    activation: np.ndarray  # per node: activation code (`ACTIVATION_CODES`) and response
    response: np.ndarray
    input_nodes: np.ndarray  # the input, output and bias nodes, each in node order
    output_nodes: np.ndarray
    bias_nodes: np.ndarray
    cyclic: bool  # a feed-forward genome whose enabled genes close a cycle (no order exists)


@jit
def _by_target(
    sp: np.ndarray, dp: np.ndarray, weight: np.ndarray, count: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edges `sp[e] → dp[e]` (weight `weight[e]`) grouped by target, each group in edge
    order: node n's are `src[start[n]:start[n + 1]]`, `w[...]` (a counting sort)."""
    start = np.zeros(count + 1, dtype=np.int64)
    for e in range(dp.shape[0]):
        start[dp[e] + 1] += 1
    for n in range(count):
        start[n + 1] += start[n]
    fill = start[:-1].copy()
    src = np.empty(dp.shape[0], dtype=np.int64)
    w = np.empty(dp.shape[0], dtype=np.float64)
    for e in range(dp.shape[0]):
        j = fill[dp[e]]
        src[j], w[j] = sp[e], weight[e]
        fill[dp[e]] += 1
    return start, src, w


@jit(inline=True)
def _nodes_of(kinds: np.ndarray, code: int) -> np.ndarray:
    """The positions of the nodes of one type, in node order."""
    n = 0
    for t in kinds:
        if t == code:
            n += 1
    found = np.empty(n, dtype=np.int64)
    n = 0
    for k in range(kinds.shape[0]):
        if kinds[k] == code:
            found[n] = k
            n += 1
    return found


@jit
def row_layout(store: GenomeStore, row: int, recurrent: bool) -> Layout:
    """The layout of the genome in `row` (the module's rules), in O(genes + nodes) but for the
    level sort, an insertion sort of a nearly sorted order: a child is laid out at every birth."""
    genes, count = store.conn_count[row], store.node_count[row]
    src_ids, dst_ids = store.src[row, :genes], store.dst[row, :genes]
    enabled, weight = store.enabled[row, :genes], store.weight[row, :genes]
    back = (
        gene_back_edges(store.inn[row, :genes], src_ids, dst_ids, enabled)
        if recurrent
        else np.zeros(genes, dtype=np.bool_)
    )
    ids = store.node_id[row, :count]
    kinds = store.node_type[row, :count]
    sp, dp = positions(ids, src_ids), positions(ids, dst_ids)
    forwards = backs = 0
    for g in range(genes):
        if enabled[g] and back[g]:
            backs += 1
        elif enabled[g]:
            forwards += 1
    # The forward and the back edges (node positions, weights), each in gene order.
    fsp, fdp = np.empty(forwards, np.int64), np.empty(forwards, np.int64)
    bsp, bdp = np.empty(backs, np.int64), np.empty(backs, np.int64)
    fw, bw = np.empty(forwards), np.empty(backs)
    f = b = 0
    for g in range(genes):
        if enabled[g] and not back[g]:
            fsp[f], fdp[f], fw[f] = sp[g], dp[g], weight[g]
            f += 1
        elif enabled[g]:
            bsp[b], bdp[b], bw[b] = sp[g], dp[g], weight[g]
            b += 1
    in_start, in_src, in_weight = _by_target(fsp, fdp, fw, count)
    back_start, back_src, back_weight = _by_target(bsp, bdp, bw, count)
    topological = topological_order(fsp, fdp, count)
    level = np.zeros(count, dtype=np.int64)
    evaluated = np.empty(topological.shape[0], dtype=np.int64)
    k = 0
    for n in topological:
        if kinds[n] != INPUT and kinds[n] != BIAS:
            deepest = 0
            for i in range(in_start[n], in_start[n + 1]):
                deepest = max(deepest, level[in_src[i]])
            level[n] = deepest + 1
            evaluated[k] = n
            k += 1
    order = evaluated[:k]
    for i in range(1, k):  # stably by level: an insertion sort, as the topological order is
        n = order[i]  # nearly sorted by level already
        j = i
        while j > 0 and level[order[j - 1]] > level[n]:
            order[j] = order[j - 1]
            j -= 1
        order[j] = n
    return Layout(
        order,
        level,
        in_start,
        in_src,
        in_weight,
        back_start,
        back_src,
        back_weight,
        store.node_act[row, :count].astype(np.int64),
        store.node_resp[row, :count].copy(),
        _nodes_of(kinds, INPUT),
        _nodes_of(kinds, OUTPUT),
        _nodes_of(kinds, BIAS),
        topological.shape[0] != count,
    )


def genome_layout(genome: Genome) -> Layout:
    """`genome`'s layout, through a one-row store (`row_layout`)."""
    genes, nodes = max(1, len(genome.connections)), max(1, len(genome.nodes))
    store = put_genome(new_store(1, genes, nodes), 0, genome)
    return row_layout(store, 0, genome.mode == "recurrent")
