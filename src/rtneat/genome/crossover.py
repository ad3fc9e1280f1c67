"""Crossover of two genomes in a `GenomeStore` (thesis §4.2, Stanley 2002 §3.2), compiled.

The fitter parent (the first on equal fitness) gives every gene in its order, matching genes'
weights blended `b·w_fitter + (1−b)·w_other`; when both are equally fit, the other's disjoint and
excess genes follow in its order, minus, feed-forward, any that would close a cycle.
"""

from __future__ import annotations

import numpy as np

from rtneat.genome.graph import reaches
from rtneat.genome.store import GenomeStore, copy_nodes, find
from rtneat.jit import jit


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
    copy_nodes(store, fitter, store, child)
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
        if not recurrent and known and reaches(src[child], dst[child], n, b, a):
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
