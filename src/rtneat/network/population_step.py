"""The whole population evaluated in one call: every agent's program packed in flat arrays and
stepped by `population_step` (`rtneat.jit.jit`: numba, or plain Python under RTNEAT_NO_JIT,
the same bits).

Each agent's program (`agent_program`, from its `Layout`) follows SPEC §1: inputs and bias (1.0)
take their values, every other node, level by level, is `act(response · Σ w·value(src))` over
its enabled incoming connections, summed left to right in gene order (no fused multiply-add),
and in recurrent mode its back edges, summed apart over the previous step, are added, and every
value is kept within ±`activations.RECURRENT_BOUND`.

`population_step` runs blocks of agents level by level: the nodes of one level never feed each
other, so their sums are independent work, and their sigmoids run as one block
(`activations.sigmoid_block`). Each agent's program is packed contiguously (node records and
connections sorted by depth level, node values in a small per-agent block); `plan_block` turns a
block's programs into a plan whose nodes are grouped by level and fan-in, which the kernel sums
as a few vectorised passes per group (about twice as fast in float32 as walking the programs,
whose per-node loops vary in length). An agent swapped since its block was planned is walked
from its program until enough of them make the kernel re-plan the block.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rtneat.genome.store import GenomeStore
from rtneat.jit import jit
from rtneat.network.activations import activate, bounded, sigmoid_block
from rtneat.network.layout import Layout, row_layout

# Columns of a node record (`agent_program`): one 8-byte row per node.
NODE, FORWARD, BACK, LEVEL = range(4)
MAX_CELLS = 2**16 - 1  # local cells (and so fan-in and level) an agent's program may have

# Agents per block: a block's plan (`plan_block`) sorts all its agents' nodes together, and all
# levels of one block run before the next block, so the block's plan and values stay in L2 cache
# across its levels. Smaller blocks measured slower (fewer nodes share a fan-in), larger no faster.
CHUNK = 512

# Columns of a block's row in `block_plan`: where its regions of the plan arrays start and how
# big they are (set by `PackedPopulation`), and how many levels its plan has (set by `plan_block`).
NODE_START, NODE_ROOM, EDGE_START, EDGE_ROOM, LEVELS = range(5)
# Columns of `level_plan` (one row per level of a block, from the block's NODE_START) and of
# `bucket_plan` (one row per bucket, same region): half-open ranges of absolute rows.
BUCKETS_FROM, BUCKETS_TO, NODES_FROM, NODES_TO, OTHERS_FROM, OTHERS_TO = range(6)
FAN_IN, SIZE, EDGES_AT, NODES_AT = range(4)


@jit
def agent_program(net: Layout) -> Any:
    """One agent's program from its layout: (record, activation, response, source, weight,
    cells), cells -1 if the layout is cyclic.

    Local cells: inputs 0..k-1, bias k, outputs k+1..k+m (node order), then the hidden nodes in
    evaluation order. One record per evaluated node, in evaluation order (so sorted by level):
    its cell, forward and back edge counts and level; its connections follow the previous
    node's, forward then back edges, each in gene order, reading local cells."""
    count = net.activation.shape[0]
    local = np.full(count, -1, dtype=np.int64)
    cells = 0
    for nodes in (net.input_nodes, net.bias_nodes, net.output_nodes):
        for n in nodes:
            local[n] = cells
            cells += 1
    for n in net.order:
        if local[n] < 0:
            local[n] = cells
            cells += 1
    evaluated = net.order.shape[0]
    record = np.empty((evaluated, 4), dtype=np.uint16)
    activation = np.empty(evaluated, dtype=np.int8)
    response = np.empty(evaluated)
    edges = net.src.shape[0] + net.back_src.shape[0]
    source = np.empty(edges, dtype=np.uint16)
    weight = np.empty(edges)
    e = 0
    for i in range(evaluated):
        n = net.order[i]
        record[i, NODE] = local[n]
        record[i, FORWARD] = net.in_start[n + 1] - net.in_start[n]
        record[i, BACK] = net.back_start[n + 1] - net.back_start[n]
        record[i, LEVEL] = net.level[n]
        activation[i] = net.activation[n]
        response[i] = net.response[n]
        for j in range(net.in_start[n], net.in_start[n + 1]):
            source[e] = local[net.src[j]]
            weight[e] = net.weight[j]
            e += 1
        for j in range(net.back_start[n], net.back_start[n + 1]):
            source[e] = local[net.back_src[j]]
            weight[e] = net.back_weight[j]
            e += 1
    return record, activation, response, source, weight, -1 if net.cyclic else cells


@jit
def row_program(store: GenomeStore, row: int, recurrent: bool) -> Any:
    """`agent_program` of the genome in `row` (a brain swap's cost, §2.9 step 6)."""
    return agent_program(row_layout(store, row, recurrent))


@jit
def plan_block(
    first: int,
    last: int,
    value_base: np.ndarray,
    record_start: np.ndarray,
    record_count: np.ndarray,
    connection_start: np.ndarray,
    record: np.ndarray,
    record_activation: np.ndarray,
    record_response: np.ndarray,
    source: np.ndarray,
    weight: np.ndarray,
    block_plan: np.ndarray,
    level_plan: np.ndarray,
    bucket_plan: np.ndarray,
    node_cell: np.ndarray,
    node_response: np.ndarray,
    node_activation: np.ndarray,
    others: np.ndarray,
    back_start: np.ndarray,
    edge_cell: np.ndarray,
    edge_weight: np.ndarray,
) -> None:
    """Rewrite the plan of the block of agents `first..last-1` from their packed programs.

    The plan lists the block's nodes sorted by (level, fan-in): each run of one level and one
    fan-in f is a bucket whose edges are stored slot-major (the j-th edges of all its nodes side
    by side), so `population_step` sums a bucket as f passes over contiguous weights and value
    cells, with no per-node loop of varying length, in a form LLVM vectorises with AVX-512
    gathers. Each node's sum still adds its
    edges in gene order: only which nodes share a pass changed. Value cells are absolute
    (`value_base` added in), so the sums read no per-agent offset. A node's back edges follow
    all forward edges, node by node from `back_start`. About 150 µs for a block of 40-connection
    agents: `PackedPopulation` re-plans a block after swaps into an eighth of it, not after each.
    """
    b = first // CHUNK
    node0 = block_plan[b, NODE_START]
    count = 0
    for a in range(first, last):
        count += record_count[a]
    row = np.empty(count, dtype=np.int64)  # per node: record, first edge, value base, sort keys
    edge = np.empty(count, dtype=np.int64)
    base = np.empty(count, dtype=np.int64)
    level = np.empty(count, dtype=np.int64)
    fan_in = np.empty(count, dtype=np.int64)
    n = 0
    for a in range(first, last):
        c = connection_start[a]
        for r in range(record_start[a], record_start[a] + record_count[a]):
            row[n] = r
            edge[n] = c
            base[n] = value_base[a]
            level[n] = record[r, LEVEL]
            fan_in[n] = record[r, FORWARD]
            c += np.int64(record[r, FORWARD]) + np.int64(record[r, BACK])
            n += 1
    # Counting sort by fan-in, then stably by level: sorted by (level, fan-in).
    by_fan_in = np.empty(count, dtype=np.int64)
    order = np.empty(count, dtype=np.int64)
    for key, unsorted, into in ((fan_in, np.arange(count), by_fan_in), (level, by_fan_in, order)):
        tally = np.zeros(key.max() + 2 if count else 1, dtype=np.int64)
        for i in range(count):
            tally[key[i] + 1] += 1
        for v in range(len(tally) - 1):
            tally[v + 1] += tally[v]
        for u in unsorted:
            into[tally[key[u]]] = u
            tally[key[u]] += 1
    e = block_plan[b, EDGE_START]
    back = e + fan_in.sum()
    level_row = node0
    bucket = node0
    other = node0
    i = 0
    while i < count:
        lv = level[order[i]]
        level_plan[level_row, BUCKETS_FROM] = bucket
        level_plan[level_row, NODES_FROM] = node0 + i
        level_plan[level_row, OTHERS_FROM] = other
        while i < count and level[order[i]] == lv:
            f = fan_in[order[i]]
            size = 1
            while i + size < count and level[order[i + size]] == lv:
                if fan_in[order[i + size]] != f:
                    break
                size += 1
            bucket_plan[bucket, FAN_IN] = f
            bucket_plan[bucket, SIZE] = size
            bucket_plan[bucket, EDGES_AT] = e
            bucket_plan[bucket, NODES_AT] = node0 + i
            for t in range(size):
                u = order[i + t]
                r = row[u]
                at = node0 + i + t
                node_cell[at] = base[u] + np.int64(record[r, NODE])
                node_response[at] = record_response[r]
                node_activation[at] = record_activation[r]
                if record_activation[r] != 0:  # not a sigmoid: rewritten after the level's block
                    others[other] = at
                    other += 1
                for j in range(f):
                    edge_cell[e + j * size + t] = base[u] + np.int64(source[edge[u] + j])
                    edge_weight[e + j * size + t] = weight[edge[u] + j]
                back_start[at] = back
                for j in range(f, f + np.int64(record[r, BACK])):
                    edge_cell[back] = base[u] + np.int64(source[edge[u] + j])
                    edge_weight[back] = weight[edge[u] + j]
                    back += 1
            e += f * size
            bucket += 1
            i += size
        level_plan[level_row, BUCKETS_TO] = bucket
        level_plan[level_row, NODES_TO] = node0 + i
        level_plan[level_row, OTHERS_TO] = other
        level_row += 1
    back_start[node0 + count] = back
    block_plan[b, LEVELS] = level_row - node0


@jit
def population_step(
    inputs: np.ndarray,
    outputs: np.ndarray,
    values: np.ndarray,
    previous: np.ndarray,
    recurrent: bool,
    scaled: bool,
    value_base: np.ndarray,
    record_start: np.ndarray,
    record_count: np.ndarray,
    connection_start: np.ndarray,
    record: np.ndarray,
    record_activation: np.ndarray,
    record_response: np.ndarray,
    source: np.ndarray,
    weight: np.ndarray,
    stale: np.ndarray,
    walked: np.ndarray,
    block_plan: np.ndarray,
    level_plan: np.ndarray,
    bucket_plan: np.ndarray,
    node_cell: np.ndarray,
    node_response: np.ndarray,
    node_activation: np.ndarray,
    others: np.ndarray,
    back_start: np.ndarray,
    edge_cell: np.ndarray,
    edge_weight: np.ndarray,
    cursor: np.ndarray,
    sums: np.ndarray,
    target: np.ndarray,
    scale: np.ndarray,
) -> None:
    """One step of every agent: agent a's nodes live at `values[value_base[a] + local]`.

    Local layout: inputs 0..k-1, bias k, outputs k+1..k+m, then hidden nodes. Agent a's records
    (one per non-source node, sorted by level 1, 2, ... with no gaps) start at `record_start[a]`,
    its connections at `connection_start[a]`, consumed in order: record r sums
    `record[r, FORWARD]` connections over this step's values, then `record[r, BACK]` back edges
    over `previous` (recurrent mode), and writes local cell `record[r, NODE]`.

    Agents go in blocks of `CHUNK`, each evaluated from its plan (`plan_block`), rewritten first
    if the block is `stale`. In a block, back-edge sums of the plan come first (recurrent mode),
    into `sums[2]`. Then level L: the level's buckets sum into `sums[0]` (per node `total = 0;
    total += w·value` per edge in gene order, as the walk below does), one sigmoid block fills
    `sums[1]`, the writes follow, and the level's few other activations (`others`) are rewritten
    by `activate`. An agent swapped since the plan was written is `walked` after the plan has run
    (the plan's nodes of its old program still write into its node cells, never its inputs,
    and the walk rewrites every node cell before a node of the new program reads it): level by level over the walked agents (`cursor` rows hold where each
    stopped: record, connection, end, value base), each level's sums into `sums[0]` with the
    cells they go to (`target[0]`), one sigmoid block, the writes, then the other activations
    (`target[1]`, their records in `target[2]`). A slot without nodes outputs zeros.
    `recurrent` and `scaled` (any response ≠ 1; `1·x` is `x`, so skipping it changes no bit) are
    loop-invariant, so the compiler makes a copy of the loops for each case. Value cells are
    unsigned: no access pays for negative-index wraparound.
    """
    u1 = np.uint64(1)
    k, m = inputs.shape[1], outputs.shape[1]
    z, y, delayed = sums[0], sums[1], sums[2]
    scale_bits = scale.view(np.int32)
    zero = values.dtype.type(0.0)
    for first in range(0, inputs.shape[0], CHUNK):
        last = min(first + CHUNK, inputs.shape[0])
        b = first // CHUNK
        if stale[b]:
            plan_block(
                first,
                last,
                value_base,
                record_start,
                record_count,
                connection_start,
                record,
                record_activation,
                record_response,
                source,
                weight,
                block_plan,
                level_plan,
                bucket_plan,
                node_cell,
                node_response,
                node_activation,
                others,
                back_start,
                edge_cell,
                edge_weight,
            )
            stale[b] = False
            walked[first:last] = False
        live = 0
        for a in range(first, last):
            base = np.uint64(value_base[a])
            for j in range(k):
                values[base + np.uint64(j)] = inputs[a, j]
            values[base + np.uint64(k)] = 1.0
            if walked[a]:  # (a branch on `record_count[a]` too would wait for its load)
                cursor[live, 0] = record_start[a]
                cursor[live, 1] = connection_start[a]
                cursor[live, 2] = record_start[a] + record_count[a]
                cursor[live, 3] = value_base[a]
                live += 1
        node0 = block_plan[b, NODE_START]
        levels = block_plan[b, LEVELS]
        if recurrent and levels:
            for at in range(node0, level_plan[node0 + levels - 1, NODES_TO]):
                back_sum = zero
                for e in range(back_start[at], back_start[at + 1]):
                    back_sum += edge_weight[e] * previous[np.uint64(edge_cell[e])]
                delayed[at - node0] = back_sum
        for level_row in range(node0, node0 + levels):
            start = level_plan[level_row, NODES_FROM]
            for q in range(level_plan[level_row, BUCKETS_FROM], level_plan[level_row, BUCKETS_TO]):
                size = bucket_plan[q, SIZE]
                e = bucket_plan[q, EDGES_AT]
                total_of = z[bucket_plan[q, NODES_AT] - start :][:size]
                total_of[:] = zero
                for _ in range(bucket_plan[q, FAN_IN]):
                    cell = edge_cell[e : e + size]
                    w = edge_weight[e : e + size]
                    for t in range(size):
                        total_of[t] += w[t] * values[np.uint64(cell[t])]
                    e += size
            count = level_plan[level_row, NODES_TO] - start
            if recurrent:  # loop-invariant: compiled as a copy of the loop without it
                for i in range(count):
                    z[i] += delayed[start - node0 + i]
            if scaled:  # 1·x is x
                for i in range(count):
                    z[i] = node_response[start + i] * z[i]
            sigmoid_block(z, y, scale, scale_bits, count)
            for i in range(count):
                values[np.uint64(node_cell[start + i])] = y[i]
            for o in range(level_plan[level_row, OTHERS_FROM], level_plan[level_row, OTHERS_TO]):
                at = others[o]
                y_at = activate(node_activation[at], z[at - start])
                values[np.uint64(node_cell[at])] = bounded(y_at) if recurrent else y_at
        level = 1
        while live:  # the walked agents, level by level: an agent's nodes wait on each other
            n = np.uint64(0)
            walked_others = np.uint64(0)
            kept = 0
            for i in range(live):
                r = np.uint64(cursor[i, 0])
                c = np.uint64(cursor[i, 1])
                end = np.uint64(cursor[i, 2])
                base = np.uint64(cursor[i, 3])
                while r < end and record[r, LEVEL] == level:
                    total = zero
                    stop = c + np.uint64(record[r, FORWARD])
                    while c < stop:
                        total += weight[c] * values[base + np.uint64(source[c])]
                        c += u1
                    if recurrent:
                        back_sum = zero
                        stop = c + np.uint64(record[r, BACK])
                        while c < stop:
                            back_sum += weight[c] * previous[base + np.uint64(source[c])]
                            c += u1
                        total += back_sum
                    z[n] = record_response[r] * total if scaled else total
                    target[0, n] = base + np.uint64(record[r, NODE])
                    if record_activation[r] != 0:  # not a sigmoid: rewritten after the block
                        target[1, walked_others] = n
                        target[2, walked_others] = r
                        walked_others += u1
                    n += u1
                    r += u1
                cursor[kept, 0] = r  # an agent past its last level leaves the walk
                cursor[kept, 1] = c
                cursor[kept, 2] = end
                cursor[kept, 3] = base
                kept += 1 if r < end else 0
            live = kept
            sigmoid_block(z, y, scale, scale_bits, int(n))
            for i in range(int(n)):
                values[np.uint64(target[0, i])] = y[i]
            for i in range(np.int64(walked_others)):
                sum_at = np.uint64(target[1, i])
                code = record_activation[np.uint64(target[2, i])]
                y_at = activate(code, z[sum_at])
                values[np.uint64(target[0, sum_at])] = bounded(y_at) if recurrent else y_at
            level += 1
        for a in range(first, last):
            base = np.uint64(value_base[a]) + np.uint64(k + 1)
            empty = not record_count[a]  # (a cleared slot's old plan nodes wrote its cells)
            for j in range(m):
                outputs[a, j] = zero if empty else values[base + np.uint64(j)]
