"""Genome operations on `GenomeRows` rows, compiled (numba): copy, crossover, eq. 9 distance.

Each is the twin of its `Genome` version, bit for bit: `crossover_row` of `crossover.crossover`,
`dense_distance` of `distance.compatibility_distance`. A store is passed as the tuple
`GenomeRows.arrays()`; rows of one store or of two.
Imported only when numba is available (the compiled loop, `rtneat.evolution.compiled`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rtneat.jit import njit

HIDDEN = 3


@njit
def copy_row(source: Any, row: int, target: Any, to: int) -> None:
    """Row `to` of store `target` becomes a copy of row `row` of `source` (fitness included)."""
    n = source[0][row]
    target[0][to] = n
    for k in range(n):
        target[1][to, k] = source[1][row, k]
        target[2][to, k] = source[2][row, k]
        target[3][to, k] = source[3][row, k]
        target[4][to, k] = source[4][row, k]
        target[5][to, k] = source[5][row, k]
        target[12][to, k] = source[12][row, k]
        target[13][to, k] = source[13][row, k]
        target[14][to, k] = source[14][row, k]
    _copy_nodes(source, row, target, to)
    target[11][to] = source[11][row]


@njit
def _copy_nodes(source: Any, row: int, target: Any, to: int) -> None:
    m = source[6][row]
    target[6][to] = m
    for k in range(m):
        target[7][to, k] = source[7][row, k]
        target[8][to, k] = source[8][row, k]
        target[9][to, k] = source[9][row, k]
        target[10][to, k] = source[10][row, k]


@njit
def sort_row(store: Any, row: int) -> None:
    """Recompute the row's eq. 9 view (`sorted_inn`, `sorted_weight`, `rank`) after a change."""
    n = store[0][row]
    inn = store[1][row, :n]
    order = np.argsort(inn)
    for k in range(n):
        g = order[k]
        store[12][row, k] = inn[g]
        store[13][row, k] = store[4][row, g]
        store[14][row, g] = k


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
    n = store[0][row]
    src, dst = store[2][row], store[3][row]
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
    fitness = store[11]
    fa = 0.0 if np.isnan(fitness[a]) else fitness[a]
    fb = 0.0 if np.isnan(fitness[b]) else fitness[b]
    fitter, other = (b, a) if fb > fa else (a, b)
    rest = 1.0 - blend
    inn, src, dst, weight, enabled = store[1], store[2], store[3], store[4], store[5]
    nf, no = store[0][fitter], store[0][other]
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
    store[0][child] = nf
    _copy_nodes(store, fitter, store, child)
    fitness[child] = np.nan
    if fa == fb:
        _add_genes_of_equal_parent(store, child, other)


@njit
def _add_genes_of_equal_parent(store: Any, child: int, other: int) -> None:
    inn, src, dst, weight, enabled = store[1], store[2], store[3], store[4], store[5]
    node_id = store[7]
    for g in range(store[0][other]):
        n = store[0][child]
        if find(inn[child], n, inn[other, g]) >= 0:
            continue
        a, b = src[other, g], dst[other, g]
        m = store[6][child]
        known = find(node_id[child], m, a) >= 0 and find(node_id[child], m, b) >= 0
        if known and _reaches(store, child, b, a):
            continue
        for end in (a, b):
            if find(node_id[child], store[6][child], end) < 0:
                k = find(node_id[other], store[6][other], end)
                to = store[6][child]
                store[7][child, to] = store[7][other, k]
                store[8][child, to] = store[8][other, k]
                store[9][child, to] = store[9][other, k]
                store[10][child, to] = store[10][other, k]
                store[6][child] = to + 1
        inn[child, n] = inn[other, g]
        src[child, n] = a
        dst[child, n] = b
        weight[child, n] = weight[other, g]
        enabled[child, n] = enabled[other, g]
        store[0][child] = n + 1


@njit
def scatter_weights(store: Any, row: int, dense: Any) -> None:
    """dense[innovation] = the row's weight of that gene (`dense` spans the run's innovations)."""
    for g in range(store[0][row]):
        dense[store[1][row, g]] = store[4][row, g]


@njit
def clear_weights(store: Any, row: int, dense: Any) -> None:
    """Undo `scatter_weights`: the row's entries back to NaN."""
    for g in range(store[0][row]):
        dense[store[1][row, g]] = np.nan


@njit
def dense_distance(a: Any, ra: int, b: Any, rb: int, dense: Any, c1: float, c2: float,
                   c3: float) -> float:  # fmt: skip
    """δ of eq. 9 between row `ra` of `a` and row `rb` of `b`, whose weights are scattered in
    `dense` (NaN elsewhere). `compatibility_distance`'s operations in its order: |Δw| summed over
    a's matching genes in a's gene order, excess genes counted beyond the older newest gene."""
    return _distance(
        a[1][ra], a[4][ra], a[12][ra], a[0][ra], b[12][rb], b[0][rb], dense, c1, c2, c3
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
