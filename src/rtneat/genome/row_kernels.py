"""Genome operations on `GenomeStore` rows, compiled (numba): copy, crossover, eq. 9 distance.

Each is the twin of its `Genome` version, bit for bit: `crossover_row` of `crossover.crossover`,
`dense_distance` of `distance.compatibility_distance`. A store is passed as the tuple
`GenomeStore`; rows of one store or of two.
Imported only when numba is available (the compiled loop, `rtneat.evolution.compiled`).
"""

from __future__ import annotations

import numpy as np

from rtneat.genome.store import GenomeStore
from rtneat.jit import jit


@jit
def copy_row(source: GenomeStore, row: int, target: GenomeStore, to: int) -> None:
    """Row `to` of store `target` becomes a copy of row `row` of `source` (fitness included)."""
    n = source.conn_count[row]
    target.conn_count[to] = n
    target.inn[to, :n] = source.inn[row, :n]
    target.src[to, :n] = source.src[row, :n]
    target.dst[to, :n] = source.dst[row, :n]
    target.weight[to, :n] = source.weight[row, :n]
    target.enabled[to, :n] = source.enabled[row, :n]
    target.sorted_inn[to, :n] = source.sorted_inn[row, :n]
    target.sorted_weight[to, :n] = source.sorted_weight[row, :n]
    target.rank[to, :n] = source.rank[row, :n]
    _copy_nodes(source, row, target, to)
    target.fitness[to] = source.fitness[row]


@jit
def _copy_nodes(source: GenomeStore, row: int, target: GenomeStore, to: int) -> None:
    m = source.node_count[row]
    target.node_count[to] = m
    target.node_id[to, :m] = source.node_id[row, :m]
    target.node_type[to, :m] = source.node_type[row, :m]
    target.node_act[to, :m] = source.node_act[row, :m]
    target.node_resp[to, :m] = source.node_resp[row, :m]


@jit
def sort_row(store: GenomeStore, row: int) -> None:
    """Recompute the row's eq. 9 view (`sorted_inn`, `sorted_weight`, `rank`) after a change."""
    n = store.conn_count[row]
    inn = store.inn[row, :n]
    order = np.argsort(inn)
    for k in range(n):
        g = order[k]
        store.sorted_inn[row, k] = inn[g]
        store.sorted_weight[row, k] = store.weight[row, g]
        store.rank[row, g] = k


@jit
def find(values: np.ndarray, count: int, value: int) -> int:
    """Position of `value` among the first `count` entries, or -1."""
    for k in range(count):
        if values[k] == value:
            return k
    return -1


@jit
def _reaches(store: GenomeStore, row: int, start: int, target: int) -> bool:
    """Whether the row's genes (enabled or not) lead from node `start` to node `target`."""
    if start == target:
        return True
    n = store.conn_count[row]
    src, dst = store.src[row], store.dst[row]
    stack = [start]
    seen = {start}
    while len(stack) > 0:
        node = stack.pop()
        for g in range(n):
            if src[g] == node:
                nxt = dst[g]
                if nxt == target:
                    return True
                if nxt not in seen:
                    seen.add(nxt)
                    stack.append(nxt)
    return False


@jit
def crossover_row(store: GenomeStore, a: int, b: int, child: int, blend: float,
                  recurrent: bool) -> None:  # fmt: skip
    """Row `child` becomes the crossover of rows `a` and `b` (`crossover.crossover` exactly).

    The fitter parent (a on ties) gives the genes in its order, matching genes blended; on equal
    fitness the other's remaining genes follow in its order, minus (feed-forward) those closing a
    cycle. The child's fitness is unset (NaN).
    """
    fitness = store.fitness
    fa = 0.0 if np.isnan(fitness[a]) else fitness[a]
    fb = 0.0 if np.isnan(fitness[b]) else fitness[b]
    fitter, other = (b, a) if fb > fa else (a, b)
    rest = 1.0 - blend
    inn, src, dst, weight, enabled = store.inn, store.src, store.dst, store.weight, store.enabled
    nf, no = store.conn_count[fitter], store.conn_count[other]
    for g in range(nf):
        inn[child, g] = inn[fitter, g]
        src[child, g] = src[fitter, g]
        dst[child, g] = dst[fitter, g]
        enabled[child, g] = enabled[fitter, g]
        match = find(inn[other], no, inn[fitter, g])
        if match >= 0:
            weight[child, g] = blend * weight[fitter, g] + rest * weight[other, match]
        else:
            weight[child, g] = weight[fitter, g]
    store.conn_count[child] = nf
    _copy_nodes(store, fitter, store, child)
    fitness[child] = np.nan
    if fa == fb:
        _add_genes_of_equal_parent(store, child, other, recurrent)


@jit
def _add_genes_of_equal_parent(store: GenomeStore, child: int, other: int,
                               recurrent: bool) -> None:  # fmt: skip
    inn, src, dst, weight, enabled = store.inn, store.src, store.dst, store.weight, store.enabled
    node_id = store.node_id
    for g in range(store.conn_count[other]):
        n = store.conn_count[child]
        if find(inn[child], n, inn[other, g]) >= 0:
            continue
        a, b = src[other, g], dst[other, g]
        m = store.node_count[child]
        known = find(node_id[child], m, a) >= 0 and find(node_id[child], m, b) >= 0
        if not recurrent and known and _reaches(store, child, b, a):
            continue
        for end in (a, b):
            if find(node_id[child], store.node_count[child], end) < 0:
                k = find(node_id[other], store.node_count[other], end)
                to = store.node_count[child]
                store.node_id[child, to] = store.node_id[other, k]
                store.node_type[child, to] = store.node_type[other, k]
                store.node_act[child, to] = store.node_act[other, k]
                store.node_resp[child, to] = store.node_resp[other, k]
                store.node_count[child] = to + 1
        inn[child, n] = inn[other, g]
        src[child, n] = a
        dst[child, n] = b
        weight[child, n] = weight[other, g]
        enabled[child, n] = enabled[other, g]
        store.conn_count[child] = n + 1


@jit
def scatter_weights(store: GenomeStore, row: int, dense: np.ndarray) -> None:
    """dense[innovation] = the row's weight of that gene (`dense` spans the run's innovations)."""
    for g in range(store.conn_count[row]):
        dense[store.inn[row, g]] = store.weight[row, g]


@jit
def clear_weights(store: GenomeStore, row: int, dense: np.ndarray) -> None:
    """Undo `scatter_weights`: the row's entries back to NaN."""
    for g in range(store.conn_count[row]):
        dense[store.inn[row, g]] = np.nan


@jit
def dense_distance(a: GenomeStore, ra: int, b: GenomeStore, rb: int, dense: np.ndarray,
                   c1: float, c2: float,
                   c3: float) -> float:  # fmt: skip
    """δ of eq. 9 between row `ra` of `a` and row `rb` of `b`, whose weights are scattered in
    `dense` (NaN elsewhere). `compatibility_distance`'s operations in its order: |Δw| summed over
    a's matching genes in a's gene order, excess genes counted beyond the older newest gene."""
    return _distance(
        a.inn[ra],
        a.weight[ra],
        a.sorted_inn[ra],
        a.conn_count[ra],
        b.sorted_inn[rb],
        b.conn_count[rb],
        dense,
        c1,
        c2,
        c3,
    )


@jit
def _distance(a_inn: np.ndarray, a_weight: np.ndarray, a_sorted: np.ndarray, na: int,
              b_sorted: np.ndarray, nb: int,
              dense: np.ndarray, c1: float, c2: float, c3: float) -> float:  # fmt: skip
    if na == 0 and nb == 0:
        return 0.0
    weight_diff = 0.0
    matching = 0
    for g in range(na):
        w = dense[a_inn[g]]
        if w == w:  # not NaN: b has this gene
            weight_diff += abs(a_weight[g] - w)
            matching += 1
    mismatched = na + nb - 2 * matching
    excess = 0
    if mismatched and na and nb:
        newest_a, newest_b = a_sorted[na - 1], b_sorted[nb - 1]
        if newest_a > newest_b:  # a's genes newer than b's newest
            excess = _count_above(a_sorted, na, newest_b)
        else:
            excess = _count_above(b_sorted, nb, newest_a)
    elif mismatched:
        excess = mismatched
    disjoint = mismatched - excess
    n = max(na, nb)
    mean_weight = weight_diff / matching if matching else 0.0
    return (c1 * excess + c2 * disjoint) / n + c3 * mean_weight


@jit
def _count_above(sorted_inn: np.ndarray, n: int, cutoff: int) -> int:
    """How many of the first n (ascending) innovations exceed `cutoff`."""
    k = n
    while k > 0 and sorted_inn[k - 1] > cutoff:
        k -= 1
    return n - k
