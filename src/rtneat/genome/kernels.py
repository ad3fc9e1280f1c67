"""Compiled speciation: the genome loop of thesis fig. 11 over packed gene arrays (numba kernel).

Bit for bit `compatibility_distance` (thesis eq. 9): the weight differences of matching genes are
summed in the first genome's gene order with the same operations, so a kernel result equals the
dict-based one exactly. Used through `rtneat.evolution.species` once `rtneat.jit` has compiled it;
the dict-based genome loop is the fallback.
"""

from __future__ import annotations

import numpy as np

from rtneat.jit import kernel

_PACK = "int64[:, :], float64[:, :], int64[:, :], float64[:, :], int64[:]"


@kernel(f"int64[:]({_PACK}, {_PACK}, float64, float64, float64, float64)", helpers=("_distance",))
def genome_loop(
    g_inn: np.ndarray,
    g_w: np.ndarray,
    g_sinn: np.ndarray,
    g_sw: np.ndarray,
    g_len: np.ndarray,
    r_inn: np.ndarray,
    r_w: np.ndarray,
    r_sinn: np.ndarray,
    r_sw: np.ndarray,
    r_len: np.ndarray,
    threshold: float,
    c1: float,
    c2: float,
    c3: float,
) -> np.ndarray:
    """Species label of each genome row: the first representative within δt, else a new one.

    Each genome is one padded row: innovations and weights in gene order (`inn`, `w`) and sorted
    by innovation (`sinn`, `sw`), `len` genes long. Representatives likewise (`r_*`). A genome
    founding a species gets label `R + k` (the k-th new species) and is the representative later
    genomes are compared with, exactly as in the sequential genome loop.
    """
    count = g_len.shape[0]
    reps = r_len.shape[0]
    labels = np.empty(count, dtype=np.int64)
    founders = np.empty(count, dtype=np.int64)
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
            d = _distance(g_inn[g], g_w[g], g_sinn[g], na, b_inn, b_w, nb, c1, c2, c3)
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
    a_inn: np.ndarray,
    a_w: np.ndarray,
    a_sinn: np.ndarray,
    na: int,
    b_sinn: np.ndarray,
    b_sw: np.ndarray,
    nb: int,
    c1: float,
    c2: float,
    c3: float,
) -> float:
    """δ of eq. 9 between genome a (gene order, and sorted) and b (sorted), as in distance.py."""
    if na == 0 and nb == 0:
        return 0.0
    weight_diff = 0.0
    matching = 0
    for i in range(na):
        inn = a_inn[i]
        lo, hi = 0, nb
        while lo < hi:
            mid = (lo + hi) >> 1
            if b_sinn[mid] < inn:
                lo = mid + 1
            else:
                hi = mid
        if lo < nb and b_sinn[lo] == inn:
            weight_diff += abs(a_w[i] - b_sw[lo])
            matching += 1
    mismatched = na + nb - 2 * matching
    excess = 0
    if mismatched and na and nb:
        newest_a, newest_b = a_sinn[na - 1], b_sinn[nb - 1]
        cutoff = min(newest_a, newest_b)
        if newest_a > newest_b:
            for i in range(na):
                excess += a_sinn[i] > cutoff
        else:
            for i in range(nb):
                excess += b_sinn[i] > cutoff
    elif mismatched:
        excess = mismatched
    disjoint = mismatched - excess
    n = max(na, nb)
    mean_weight = weight_diff / matching if matching else 0.0
    return (c1 * excess + c2 * disjoint) / n + c3 * mean_weight
