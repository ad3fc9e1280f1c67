"""The compatibility distance δ (thesis eq. 9; Stanley 2002 eq. 1), compiled.

δ = (c1·E + c2·D)/N + c3·W̄ over the genes of two genomes: E excess genes (beyond the other's
newest innovation), D disjoint, N the larger gene count, W̄ the mean |Δw| of matching genes. One
genome's weights are scattered into a dense array indexed by innovation (`scatter_weights`), so
matching takes no merge: |Δw| summed over the other's genes in its gene order.
"""

from __future__ import annotations

import numpy as np

from rtneat.genome.store import GenomeStore
from rtneat.jit import jit


@jit(inline=True)
def scatter_weights(store: GenomeStore, row: int, dense: np.ndarray) -> None:
    """dense[innovation] = the row's weight of that gene (`dense` spans the run's innovations)."""
    for g in range(store.conn_count[row]):
        dense[store.inn[row, g]] = store.weight[row, g]


@jit(inline=True)
def clear_weights(store: GenomeStore, row: int, dense: np.ndarray) -> None:
    """Undo `scatter_weights`: the row's entries back to NaN."""
    for g in range(store.conn_count[row]):
        dense[store.inn[row, g]] = np.nan


@jit(inline=True)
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
