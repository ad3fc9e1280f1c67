"""Compiled speciation: the genome loop of thesis fig. 11 over packed gene arrays (numba kernel).

Bit for bit `compatibility_distance` (thesis eq. 9): the weight differences of matching genes are
summed in the first genome's gene order with the same operations, so a kernel result equals the
dict-based one exactly. Used through `rtneat.evolution.species` once `rtneat.jit` has compiled it;
the dict-based genome loop is the fallback.
"""

from __future__ import annotations

import numpy as np

from rtneat.jit import kernel

_PACK = "int64[:, :], float64[:, :], int64[:, :], int64[:]"


@kernel(f"int64[:]({_PACK}, {_PACK}, float64, float64, float64, float64)", helpers=("_distance",))
def genome_loop(
    g_sinn: np.ndarray,
    g_sw: np.ndarray,
    g_rank: np.ndarray,
    g_len: np.ndarray,
    r_sinn: np.ndarray,
    r_sw: np.ndarray,
    r_rank: np.ndarray,
    r_len: np.ndarray,
    threshold: float,
    c1: float,
    c2: float,
    c3: float,
) -> np.ndarray:
    """Species label of each genome row: the first representative within δt, else a new one.

    Each genome is one padded row: innovations and weights sorted by innovation (`sinn`, `sw`)
    and each gene's rank in that order, in gene order (`rank`), `len` genes long.
    Representatives likewise (`r_*`). A genome founding a species gets label `R + k` (the k-th
    new species) and is the representative later genomes are compared with, exactly as in the
    sequential genome loop.
    """
    count = g_len.shape[0]
    reps = r_len.shape[0]
    labels = np.empty(count, dtype=np.int64)
    founders = np.empty(count, dtype=np.int64)
    scratch = np.empty(g_sinn.shape[1], dtype=np.float64)
    new = 0
    for g in range(count):
        na = g_len[g]
        label = -1
        for r in range(reps + new):
            if r < reps:
                b_inn, b_w, nb = r_sinn[r], r_sw[r], r_len[r]
            else:
                f = founders[r - reps]
                b_inn, b_w, nb = g_sinn[f], g_sw[f], g_len[f]
            d = _distance(g_sinn[g], g_sw[g], g_rank[g], na, b_inn, b_w, nb, c1, c2, c3, scratch)
            if d < threshold:
                label = r
                break
        if label < 0:
            founders[new] = g
            label = reps + new
            new += 1
        labels[g] = label
    return labels


def _distance(
    a_sinn: np.ndarray,
    a_sw: np.ndarray,
    a_rank: np.ndarray,
    na: int,
    b_sinn: np.ndarray,
    b_sw: np.ndarray,
    nb: int,
    c1: float,
    c2: float,
    c3: float,
    scratch: np.ndarray,
) -> float:
    """δ of eq. 9 between genomes a and b, as distance.py computes it.

    One merge of the two sorted innovation lists finds the matching genes (their |Δw| go to
    `scratch`, by a's sorted position) and leaves the excess genes over: every gene of the newer
    genome beyond the other's newest innovation is never consumed by the merge. The |Δw| are then
    summed in a's gene order, the order distance.py sums them in.
    """
    if na == 0 and nb == 0:
        return 0.0
    i, j, matching = 0, 0, 0
    while i < na and j < nb:
        x, y = a_sinn[i], b_sinn[j]
        if x == y:
            scratch[i] = abs(a_sw[i] - b_sw[j])
            matching += 1
            i += 1
            j += 1
        elif x < y:
            scratch[i] = -1.0
            i += 1
        else:
            j += 1
    excess = (na - i) + (nb - j)
    for k in range(i, na):
        scratch[k] = -1.0
    weight_diff = 0.0
    for k in range(na):
        d = scratch[a_rank[k]]
        if d >= 0.0:
            weight_diff += d
    disjoint = na + nb - 2 * matching - excess
    n = max(na, nb)
    mean_weight = weight_diff / matching if matching else 0.0
    return (c1 * excess + c2 * disjoint) / n + c3 * mean_weight
