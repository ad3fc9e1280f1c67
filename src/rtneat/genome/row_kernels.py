"""Genome operations on `GenomeRows` rows, compiled (numba): copy, crossover, eq. 9 distance.

Each is the twin of its `Genome` version, bit for bit: `crossover_row` of `crossover.crossover`,
`dense_distance` of `distance.compatibility_distance`. A store is passed as the tuple
`GenomeRows.arrays()`; rows of one store or of two.
Imported only when numba is available (the compiled loop, `rtneat.evolution.compiled`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rtneat.genome.rows import (
    CONN_COUNT,
    DST,
    ENABLED,
    FITNESS,
    INN,
    NODE_ACT,
    NODE_COUNT,
    NODE_ID,
    NODE_RESP,
    NODE_TYPE,
    RANK,
    SORTED_INN,
    SORTED_WEIGHT,
    SRC,
    WEIGHT,
)
from rtneat.jit import njit


@njit
def copy_row(source: Any, row: int, target: Any, to: int) -> None:
    """Row `to` of store `target` becomes a copy of row `row` of `source` (fitness included)."""
    n = source[CONN_COUNT][row]
    target[CONN_COUNT][to] = n
    target[INN][to, :n] = source[INN][row, :n]
    target[SRC][to, :n] = source[SRC][row, :n]
    target[DST][to, :n] = source[DST][row, :n]
    target[WEIGHT][to, :n] = source[WEIGHT][row, :n]
    target[ENABLED][to, :n] = source[ENABLED][row, :n]
    target[SORTED_INN][to, :n] = source[SORTED_INN][row, :n]
    target[SORTED_WEIGHT][to, :n] = source[SORTED_WEIGHT][row, :n]
    target[RANK][to, :n] = source[RANK][row, :n]
    _copy_nodes(source, row, target, to)
    target[FITNESS][to] = source[FITNESS][row]


@njit
def _copy_nodes(source: Any, row: int, target: Any, to: int) -> None:
    m = source[NODE_COUNT][row]
    target[NODE_COUNT][to] = m
    target[NODE_ID][to, :m] = source[NODE_ID][row, :m]
    target[NODE_TYPE][to, :m] = source[NODE_TYPE][row, :m]
    target[NODE_ACT][to, :m] = source[NODE_ACT][row, :m]
    target[NODE_RESP][to, :m] = source[NODE_RESP][row, :m]


@njit
def sort_row(store: Any, row: int) -> None:
    """Recompute the row's eq. 9 view (`sorted_inn`, `sorted_weight`, `rank`) after a change."""
    n = store[CONN_COUNT][row]
    inn = store[INN][row, :n]
    order = np.argsort(inn)
    for k in range(n):
        g = order[k]
        store[SORTED_INN][row, k] = inn[g]
        store[SORTED_WEIGHT][row, k] = store[WEIGHT][row, g]
        store[RANK][row, g] = k


@njit
def find(values: Any, count: int, value: int) -> int:
    """Position of `value` among the first `count` entries, or -1."""
    for k in range(count):
        if values[k] == value:
            return k
    return -1


@njit
def _reaches(store: Any, row: int, start: int, target: int) -> bool:
    """Whether the row's genes (enabled or not) lead from node `start` to node `target`."""
    if start == target:
        return True
    n = store[CONN_COUNT][row]
    src, dst = store[SRC][row], store[DST][row]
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


@njit
def crossover_row(store: Any, a: int, b: int, child: int, blend: float) -> None:
    """Row `child` becomes the crossover of rows `a` and `b` (`crossover.crossover` exactly).

    The fitter parent (a on ties) gives the genes in its order, matching genes blended; on equal
    fitness the other's remaining genes follow in its order, minus those closing a cycle (the
    compiled loop is feed-forward only). The child's fitness is unset (NaN).
    """
    fitness = store[FITNESS]
    fa = 0.0 if np.isnan(fitness[a]) else fitness[a]
    fb = 0.0 if np.isnan(fitness[b]) else fitness[b]
    fitter, other = (b, a) if fb > fa else (a, b)
    rest = 1.0 - blend
    inn, src, dst, weight, enabled = (
        store[INN],
        store[SRC],
        store[DST],
        store[WEIGHT],
        store[ENABLED],
    )
    nf, no = store[CONN_COUNT][fitter], store[CONN_COUNT][other]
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
    store[CONN_COUNT][child] = nf
    _copy_nodes(store, fitter, store, child)
    fitness[child] = np.nan
    if fa == fb:
        _add_genes_of_equal_parent(store, child, other)


@njit
def _add_genes_of_equal_parent(store: Any, child: int, other: int) -> None:
    inn, src, dst, weight, enabled = (
        store[INN],
        store[SRC],
        store[DST],
        store[WEIGHT],
        store[ENABLED],
    )
    node_id = store[NODE_ID]
    for g in range(store[CONN_COUNT][other]):
        n = store[CONN_COUNT][child]
        if find(inn[child], n, inn[other, g]) >= 0:
            continue
        a, b = src[other, g], dst[other, g]
        m = store[NODE_COUNT][child]
        known = find(node_id[child], m, a) >= 0 and find(node_id[child], m, b) >= 0
        if known and _reaches(store, child, b, a):
            continue
        for end in (a, b):
            if find(node_id[child], store[NODE_COUNT][child], end) < 0:
                k = find(node_id[other], store[NODE_COUNT][other], end)
                to = store[NODE_COUNT][child]
                store[NODE_ID][child, to] = store[NODE_ID][other, k]
                store[NODE_TYPE][child, to] = store[NODE_TYPE][other, k]
                store[NODE_ACT][child, to] = store[NODE_ACT][other, k]
                store[NODE_RESP][child, to] = store[NODE_RESP][other, k]
                store[NODE_COUNT][child] = to + 1
        inn[child, n] = inn[other, g]
        src[child, n] = a
        dst[child, n] = b
        weight[child, n] = weight[other, g]
        enabled[child, n] = enabled[other, g]
        store[CONN_COUNT][child] = n + 1


@njit
def scatter_weights(store: Any, row: int, dense: Any) -> None:
    """dense[innovation] = the row's weight of that gene (`dense` spans the run's innovations)."""
    for g in range(store[CONN_COUNT][row]):
        dense[store[INN][row, g]] = store[WEIGHT][row, g]


@njit
def clear_weights(store: Any, row: int, dense: Any) -> None:
    """Undo `scatter_weights`: the row's entries back to NaN."""
    for g in range(store[CONN_COUNT][row]):
        dense[store[INN][row, g]] = np.nan


@njit
def dense_distance(a: Any, ra: int, b: Any, rb: int, dense: Any, c1: float, c2: float,
                   c3: float) -> float:  # fmt: skip
    """δ of eq. 9 between row `ra` of `a` and row `rb` of `b`, whose weights are scattered in
    `dense` (NaN elsewhere). `compatibility_distance`'s operations in its order: |Δw| summed over
    a's matching genes in a's gene order, excess genes counted beyond the older newest gene."""
    return _distance(
        a[INN][ra],
        a[WEIGHT][ra],
        a[SORTED_INN][ra],
        a[CONN_COUNT][ra],
        b[SORTED_INN][rb],
        b[CONN_COUNT][rb],
        dense,
        c1,
        c2,
        c3,
    )


@njit
def _distance(a_inn: Any, a_weight: Any, a_sorted: Any, na: int, b_sorted: Any, nb: int,
              dense: Any, c1: float, c2: float, c3: float) -> float:  # fmt: skip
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


@njit
def _count_above(sorted_inn: Any, n: int, cutoff: int) -> int:
    """How many of the first n (ascending) innovations exceed `cutoff`."""
    k = n
    while k > 0 and sorted_inn[k - 1] > cutoff:
        k -= 1
    return n - k
