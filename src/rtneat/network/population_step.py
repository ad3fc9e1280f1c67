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
from rtneat.structs import Struct, struct

MAX_CELLS = 2**16 - 1  # local cells (and so fan-in and level) an agent's program may have

# Agents per block: a block's plan (`plan_block`) sorts all its agents' nodes together, and all
# levels of one block run before the next block, so the block's plan and values stay in L2 cache
# across its levels. Smaller blocks measured slower (fewer nodes share a fan-in), larger no faster.
CHUNK = 512


@struct
class Programs(Struct):
    """Every agent's program, packed: agent a's records (one per evaluated node, sorted by
    level 1, 2, ... with no gaps) start at `record_start[a]`, its connections at
    `connection_start[a]`, its value cells at `value_base[a]`; record r sums `record_forward[r]`
    connections, then `record_back[r]` back edges, and writes local cell `record_cell[r]`."""

    value_base: np.ndarray  # per agent
    record_start: np.ndarray
    record_count: np.ndarray
    connection_start: np.ndarray
    record_cell: np.ndarray  # per record (uint16)
    record_forward: np.ndarray
    record_back: np.ndarray
    record_level: np.ndarray
    record_activation: np.ndarray  # int8 (`ACTIVATION_CODES`)
    record_response: np.ndarray
    source: np.ndarray  # per connection: the local cell it reads (uint16)
    weight: np.ndarray


@struct
class Plans(Struct):
    """Each block's plan (`plan_block`), in regions of the plan arrays: block b's node rows
    start at `block_node_start[b]` (room `block_node_room[b]`), its edges at
    `block_edge_start[b]`; its levels are rows from its node start, as are its buckets (a run of
    one level and one fan-in), all half-open ranges of absolute rows."""

    stale: np.ndarray  # per block: its plan must be rewritten before it runs
    walked: np.ndarray  # per agent: swapped since its block's plan, walked from its program
    block_node_start: np.ndarray  # per block
    block_node_room: np.ndarray
    block_edge_start: np.ndarray
    block_edge_room: np.ndarray
    block_levels: np.ndarray  # set by `plan_block`
    level_buckets_from: np.ndarray  # per level row
    level_buckets_to: np.ndarray
    level_nodes_from: np.ndarray
    level_nodes_to: np.ndarray
    level_others_from: np.ndarray
    level_others_to: np.ndarray
    bucket_fan_in: np.ndarray  # per bucket row
    bucket_size: np.ndarray
    bucket_edges_at: np.ndarray
    bucket_nodes_at: np.ndarray
    node_cell: np.ndarray  # per node row: absolute value cell, response, activation
    node_response: np.ndarray
    node_activation: np.ndarray
    others: np.ndarray  # node rows whose activation is not the sigmoid
    back_start: np.ndarray  # per node row: its back edges start (recurrent mode)
    edge_cell: np.ndarray  # per edge: absolute value cell read, weight
    edge_weight: np.ndarray


@struct
class Scratch(Struct):
    """`population_step`'s buffers: a level's sums, their sigmoids and back-edge sums; the walk's
    targets (value cell, sum, record of a non-sigmoid node); the walk's cursor per walked agent
    (record, connection, end, value base)."""

    sums: np.ndarray
    sigmoids: np.ndarray
    delayed: np.ndarray
    scale: np.ndarray  # float32: `sigmoid32`'s 2^k
    target_cell: np.ndarray
    target_sum: np.ndarray
    target_record: np.ndarray
    cursor_record: np.ndarray
    cursor_connection: np.ndarray
    cursor_end: np.ndarray
    cursor_base: np.ndarray


@jit
def agent_program(net: Layout) -> Any:
    """One agent's program from its layout: (cell, forward, back, level, activation, response)
    per record, (source, weight) per connection, and its cell count, -1 if the layout is cyclic
    (`Programs`' columns).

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
    cell = np.empty(evaluated, dtype=np.uint16)
    forward = np.empty(evaluated, dtype=np.uint16)
    back = np.empty(evaluated, dtype=np.uint16)
    level = np.empty(evaluated, dtype=np.uint16)
    activation = np.empty(evaluated, dtype=np.int8)
    response = np.empty(evaluated)
    edges = net.src.shape[0] + net.back_src.shape[0]
    source = np.empty(edges, dtype=np.uint16)
    weight = np.empty(edges)
    e = 0
    for i in range(evaluated):
        n = net.order[i]
        cell[i] = local[n]
        forward[i] = net.in_start[n + 1] - net.in_start[n]
        back[i] = net.back_start[n + 1] - net.back_start[n]
        level[i] = net.level[n]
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
    cells = -1 if net.cyclic else cells
    return cell, forward, back, level, activation, response, source, weight, cells


@jit
def row_program(store: GenomeStore, row: int, recurrent: bool) -> Any:
    """`agent_program` of the genome in `row` (a brain swap's cost, §2.9 step 6)."""
    return agent_program(row_layout(store, row, recurrent))


@jit
def plan_block(first: int, last: int, programs: Programs, plans: Plans) -> None:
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
    value_base, record_start = programs.value_base, programs.record_start
    record_count, connection_start = programs.record_count, programs.connection_start
    record_cell, record_forward = programs.record_cell, programs.record_forward
    record_back, record_level = programs.record_back, programs.record_level
    record_activation, record_response = programs.record_activation, programs.record_response
    source, weight = programs.source, programs.weight
    node_cell, node_response = plans.node_cell, plans.node_response
    node_activation, others, back_start = plans.node_activation, plans.others, plans.back_start
    edge_cell, edge_weight = plans.edge_cell, plans.edge_weight
    b = first // CHUNK
    node0 = plans.block_node_start[b]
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
            level[n] = record_level[r]
            fan_in[n] = record_forward[r]
            c += np.int64(record_forward[r]) + np.int64(record_back[r])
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
    e = plans.block_edge_start[b]
    back = e + fan_in.sum()
    level_row = node0
    bucket = node0
    other = node0
    i = 0
    while i < count:
        lv = level[order[i]]
        plans.level_buckets_from[level_row] = bucket
        plans.level_nodes_from[level_row] = node0 + i
        plans.level_others_from[level_row] = other
        while i < count and level[order[i]] == lv:
            f = fan_in[order[i]]
            size = 1
            while i + size < count and level[order[i + size]] == lv:
                if fan_in[order[i + size]] != f:
                    break
                size += 1
            plans.bucket_fan_in[bucket] = f
            plans.bucket_size[bucket] = size
            plans.bucket_edges_at[bucket] = e
            plans.bucket_nodes_at[bucket] = node0 + i
            for t in range(size):
                u = order[i + t]
                r = row[u]
                at = node0 + i + t
                node_cell[at] = base[u] + np.int64(record_cell[r])
                node_response[at] = record_response[r]
                node_activation[at] = record_activation[r]
                if record_activation[r] != 0:  # not a sigmoid: rewritten after the level's block
                    others[other] = at
                    other += 1
                for j in range(f):
                    edge_cell[e + j * size + t] = base[u] + np.int64(source[edge[u] + j])
                    edge_weight[e + j * size + t] = weight[edge[u] + j]
                back_start[at] = back
                for j in range(f, f + np.int64(record_back[r])):
                    edge_cell[back] = base[u] + np.int64(source[edge[u] + j])
                    edge_weight[back] = weight[edge[u] + j]
                    back += 1
            e += f * size
            bucket += 1
            i += size
        plans.level_buckets_to[level_row] = bucket
        plans.level_nodes_to[level_row] = node0 + i
        plans.level_others_to[level_row] = other
        level_row += 1
    back_start[node0 + count] = back
    plans.block_levels[b] = level_row - node0


@jit
def population_step(
    inputs: np.ndarray,
    outputs: np.ndarray,
    values: np.ndarray,
    previous: np.ndarray,
    recurrent: bool,
    scaled: bool,
    programs: Programs,
    plans: Plans,
    scratch: Scratch,
) -> None:
    """One step of every agent: agent a's nodes live at `values[value_base[a] + local]`.

    Local layout: inputs 0..k-1, bias k, outputs k+1..k+m, then hidden nodes (`Programs`).
    Record r sums its forward connections over this step's values, then its back edges over
    `previous` (recurrent mode), and writes its local cell.

    Agents go in blocks of `CHUNK`, each evaluated from its plan (`plan_block`), rewritten first
    if the block is `stale`. In a block, back-edge sums of the plan come first (recurrent mode),
    into `delayed`. Then level L: the level's buckets sum into `sums` (per node `total = 0;
    total += w·value` per edge in gene order, as the walk below does), one sigmoid block fills
    `sigmoids`, the writes follow, and the level's few other activations (`others`) are
    rewritten by `activate`. An agent swapped since the plan was written is `walked` after the
    plan has run (the plan's nodes of its old program still write into its node cells, never
    its inputs, and the walk rewrites every node cell before a node of the new program reads
    it): level by level over the walked agents (the cursor holds where each stopped), each
    level's sums into `sums` with the cells they go to (`target_cell`), one sigmoid block, the
    writes, then the other activations (`target_sum`, their records in `target_record`). A
    slot without nodes outputs zeros. `recurrent` and `scaled` (any response ≠ 1; `1·x` is `x`,
    so skipping it changes no bit) are loop-invariant, so the compiler makes a copy of the loops
    for each case. Value cells are unsigned: no access pays for negative-index wraparound.
    """
    value_base, record_start = programs.value_base, programs.record_start
    record_count, connection_start = programs.record_count, programs.connection_start
    record_cell, record_forward = programs.record_cell, programs.record_forward
    record_back, record_level = programs.record_back, programs.record_level
    record_activation, record_response = programs.record_activation, programs.record_response
    source, weight = programs.source, programs.weight
    stale, walked = plans.stale, plans.walked
    node_cell, node_response = plans.node_cell, plans.node_response
    node_activation, others, back_start = plans.node_activation, plans.others, plans.back_start
    edge_cell, edge_weight = plans.edge_cell, plans.edge_weight
    level_nodes_from, level_nodes_to = plans.level_nodes_from, plans.level_nodes_to
    bucket_size, bucket_edges_at = plans.bucket_size, plans.bucket_edges_at
    cursor_record, cursor_connection = scratch.cursor_record, scratch.cursor_connection
    cursor_end, cursor_base = scratch.cursor_end, scratch.cursor_base
    target_cell, target_sum = scratch.target_cell, scratch.target_sum
    target_record, scale = scratch.target_record, scratch.scale
    u1 = np.uint64(1)
    k, m = inputs.shape[1], outputs.shape[1]
    z, y, delayed = scratch.sums, scratch.sigmoids, scratch.delayed
    scale_bits = scale.view(np.int32)
    zero = values.dtype.type(0.0)
    for first in range(0, inputs.shape[0], CHUNK):
        last = min(first + CHUNK, inputs.shape[0])
        b = first // CHUNK
        if stale[b]:
            plan_block(first, last, programs, plans)
            stale[b] = False
            walked[first:last] = False
        live = 0
        for a in range(first, last):
            base = np.uint64(value_base[a])
            for j in range(k):
                values[base + np.uint64(j)] = inputs[a, j]
            values[base + np.uint64(k)] = 1.0
            if walked[a]:  # (a branch on `record_count[a]` too would wait for its load)
                cursor_record[live] = record_start[a]
                cursor_connection[live] = connection_start[a]
                cursor_end[live] = record_start[a] + record_count[a]
                cursor_base[live] = value_base[a]
                live += 1
        node0 = plans.block_node_start[b]
        levels = plans.block_levels[b]
        if recurrent and levels:
            for at in range(node0, level_nodes_to[node0 + levels - 1]):
                back_sum = zero
                for e in range(back_start[at], back_start[at + 1]):
                    back_sum += edge_weight[e] * previous[np.uint64(edge_cell[e])]
                delayed[at - node0] = back_sum
        for level_row in range(node0, node0 + levels):
            start = level_nodes_from[level_row]
            for q in range(plans.level_buckets_from[level_row], plans.level_buckets_to[level_row]):
                size = bucket_size[q]
                e = bucket_edges_at[q]
                total_of = z[plans.bucket_nodes_at[q] - start :][:size]
                total_of[:] = zero
                for _ in range(plans.bucket_fan_in[q]):
                    cell = edge_cell[e : e + size]
                    w = edge_weight[e : e + size]
                    for t in range(size):
                        total_of[t] += w[t] * values[np.uint64(cell[t])]
                    e += size
            count = level_nodes_to[level_row] - start
            if recurrent:  # loop-invariant: compiled as a copy of the loop without it
                for i in range(count):
                    z[i] += delayed[start - node0 + i]
            if scaled:  # 1·x is x
                for i in range(count):
                    z[i] = node_response[start + i] * z[i]
            sigmoid_block(z, y, scale, scale_bits, count)
            for i in range(count):
                values[np.uint64(node_cell[start + i])] = y[i]
            for o in range(plans.level_others_from[level_row], plans.level_others_to[level_row]):
                at = others[o]
                y_at = activate(node_activation[at], z[at - start])
                values[np.uint64(node_cell[at])] = bounded(y_at) if recurrent else y_at
        level = 1
        while live:  # the walked agents, level by level: an agent's nodes wait on each other
            n = np.uint64(0)
            walked_others = np.uint64(0)
            kept = 0
            for i in range(live):
                r = np.uint64(cursor_record[i])
                c = np.uint64(cursor_connection[i])
                end = np.uint64(cursor_end[i])
                base = np.uint64(cursor_base[i])
                while r < end and record_level[r] == level:
                    total = zero
                    stop = c + np.uint64(record_forward[r])
                    while c < stop:
                        total += weight[c] * values[base + np.uint64(source[c])]
                        c += u1
                    if recurrent:
                        back_sum = zero
                        stop = c + np.uint64(record_back[r])
                        while c < stop:
                            back_sum += weight[c] * previous[base + np.uint64(source[c])]
                            c += u1
                        total += back_sum
                    z[n] = record_response[r] * total if scaled else total
                    target_cell[n] = base + np.uint64(record_cell[r])
                    if record_activation[r] != 0:  # not a sigmoid: rewritten after the block
                        target_sum[walked_others] = n
                        target_record[walked_others] = r
                        walked_others += u1
                    n += u1
                    r += u1
                cursor_record[kept] = r  # an agent past its last level leaves the walk
                cursor_connection[kept] = c
                cursor_end[kept] = end
                cursor_base[kept] = base
                kept += 1 if r < end else 0
            live = kept
            sigmoid_block(z, y, scale, scale_bits, int(n))
            for i in range(int(n)):
                values[np.uint64(target_cell[i])] = y[i]
            for i in range(np.int64(walked_others)):
                sum_at = np.uint64(target_sum[i])
                code = record_activation[np.uint64(target_record[i])]
                y_at = activate(code, z[sum_at])
                values[np.uint64(target_cell[sum_at])] = bounded(y_at) if recurrent else y_at
            level += 1
        for a in range(first, last):
            base = np.uint64(value_base[a]) + np.uint64(k + 1)
            empty = not record_count[a]  # (a cleared slot's old plan nodes wrote its cells)
            for j in range(m):
                outputs[a, j] = zero if empty else values[base + np.uint64(j)]
