"""Compiled EDA mutation: `EDAModel.add` and `EDAMutator.mutate` on `GenomeRows` rows (numba).

Bit for bit the Python versions on feed-forward genomes: the same Welford updates in innovation
order, the same draws in the same order, the same genes in the same dict order. The model is
kept per innovation (the run's registry gives each node pair one innovation, so this is the
Python model's per-pair statistics): `count`, `mean`, `m2`, the pair `src`/`dst`, and `order`,
the innovations in first-seen order; `sizes = [genomes, seen]`. `model_arrays` and
`model_from_arrays` convert exactly, first-seen order included.

Only import this module when numba is installed (it is a fast path; see `rtneat.jit`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rtneat.genome.row_kernels import find
from rtneat.genome.rows import (
    CONN_COUNT,
    DST,
    ENABLED,
    INN,
    NODE_COUNT,
    NODE_ID,
    NODE_TYPE,
    SRC,
    WEIGHT,
)
from rtneat.jit import njit
from rtneat.mutation.eda import EDAModel, GeneStats
from rtneat.mutation.kernels import _free_pairs, _keep_genes

COUNT, MEAN, M2, PAIR_SRC, PAIR_DST, ORDER, SIZES = range(7)  # the model tuple's arrays
GENOMES, SEEN = 0, 1  # the two entries of `sizes`


def model_arrays(model: EDAModel, capacity: int) -> tuple[np.ndarray, ...]:
    """(count, mean, m2, src, dst, order, sizes) of `model`, room for `capacity` innovations."""
    count = np.zeros(capacity, dtype=np.int64)
    mean, m2 = np.zeros(capacity), np.zeros(capacity)
    src, dst = np.zeros(capacity, dtype=np.int64), np.zeros(capacity, dtype=np.int64)
    order = np.zeros(capacity, dtype=np.int64)
    for k, ((a, b), stats) in enumerate(model.genes.items()):
        i = stats.innovation
        count[i], mean[i], m2[i], src[i], dst[i], order[k] = (
            stats.count, stats.mean, stats.m2, a, b, i,
        )  # fmt: skip
    sizes = np.array([model.genomes, len(model.genes)], dtype=np.int64)
    return count, mean, m2, src, dst, order, sizes


def model_from_arrays(arrays: tuple[np.ndarray, ...]) -> EDAModel:
    count, mean, m2, src, dst, order, sizes = arrays
    genes = {}
    for i in order[: sizes[SEEN]].tolist():
        genes[(int(src[i]), int(dst[i]))] = GeneStats(
            i, int(count[i]), float(mean[i]), float(m2[i])
        )
    return EDAModel(int(sizes[GENOMES]), genes)


def grow_model(arrays: tuple[np.ndarray, ...], capacity: int) -> tuple[np.ndarray, ...]:
    """The same model with room for `capacity` innovations."""
    grown = []
    for a in arrays[:-1]:
        wide = np.zeros(capacity, dtype=a.dtype)
        wide[: a.shape[0]] = a
        grown.append(wide)
    return (*grown, arrays[-1])


@njit
def model_reset(model: Any) -> None:
    """An empty model (`EDAMutator.build_model(reset=True)`)."""
    count, order, sizes = model[COUNT], model[ORDER], model[SIZES]
    for k in range(sizes[SEEN]):
        count[order[k]] = 0
    sizes[GENOMES] = 0
    sizes[SEEN] = 0


@njit
def model_add(pop: Any, row: int, model: Any) -> None:
    """`EDAModel.add` of the row's genome: Welford updates of its genes in innovation order."""
    count, mean, m2, src, dst, order, sizes = model
    sizes[GENOMES] += 1
    n = pop[CONN_COUNT][row]
    inn, g_src, g_dst, weight = pop[INN][row], pop[SRC][row], pop[DST][row], pop[WEIGHT][row]
    for g in np.argsort(inn[:n]):
        i = inn[g]
        if count[i] == 0:
            order[sizes[SEEN]] = i
            sizes[SEEN] += 1
            mean[i], m2[i], src[i], dst[i] = 0.0, 0.0, g_src[g], g_dst[g]
        w = weight[g]
        count[i] += 1
        delta = w - mean[i]
        mean[i] += delta / count[i]
        m2[i] += delta * (w - mean[i])


@njit
def _existence(model: Any, i: int) -> float:
    genomes = model[SIZES][GENOMES]
    return model[COUNT][i] / genomes if genomes else 0.0


@njit
def _deviation(model: Any, i: int) -> float:
    n = model[COUNT][i]
    return math.sqrt(max(model[M2][i], 0.0) / n) if n else 0.0


@njit
def eda_mutate_row(pop: Any, row: int, model: Any, power: float, structure: bool,
                   rng: Any) -> bool:  # fmt: skip
    """`EDAMutator.mutate` of the row's genome; whether it changed. The caller guarantees room
    for every model gene the genome lacks."""
    if power == 0.0 or model[SIZES][GENOMES] == 0:
        return False
    changed = _mutate_weights(pop, row, model, power, rng)
    if structure:
        removed = _remove_connections(pop, row, model, power, rng)
        changed = changed or removed.shape[0] > 0
        changed = _add_connections(pop, row, model, power, rng, removed) or changed
    return changed


@njit
def _mutate_weights(pop: Any, row: int, model: Any, power: float, rng: Any) -> bool:
    """w ← N(w + power·(μ − w), power·σ) for each gene the model holds, in gene order."""
    count, mean = model[COUNT], model[MEAN]
    n = pop[CONN_COUNT][row]
    inn, weight = pop[INN][row], pop[WEIGHT][row]
    held = [g for g in range(n) if count[inn[g]] > 0]
    if len(held) == 0:
        return False
    noise = rng.standard_normal(len(held))
    for k, g in enumerate(held):
        i = inn[g]
        loc = weight[g] + power * (mean[i] - weight[g])
        weight[g] = loc + power * _deviation(model, i) * noise[k]
    return True


@njit
def _remove_connections(pop: Any, row: int, model: Any, power: float, rng: Any) -> Any:
    """Remove each gene with probability (1 − p)·power, in innovation order; the removed ones."""
    n = pop[CONN_COUNT][row]
    if n == 0:
        return np.empty(0, dtype=np.int64)
    inn = pop[INN][row]
    draws = rng.random(n)
    keep = np.ones(n, dtype=np.bool_)
    removed = []
    for k, g in enumerate(np.argsort(inn[:n])):
        if draws[k] < (1.0 - _existence(model, inn[g])) * power:
            keep[g] = False
            removed.append(inn[g])
    if len(removed):
        _keep_genes(
            pop[CONN_COUNT], pop[INN], pop[SRC], pop[DST], pop[WEIGHT], pop[ENABLED], row, keep
        )
    return np.array(removed, dtype=np.int64)


@njit
def _valid(pop: Any, row: int) -> Any:
    """`valid_new_pairs` of the row as a matrix over node positions (see `_free_pairs`)."""
    n, m = pop[CONN_COUNT][row], pop[NODE_COUNT][row]
    return _free_pairs(
        pop[SRC][row, :n], pop[DST][row, :n], pop[NODE_ID][row, :m], pop[NODE_TYPE][row, :m]
    )


@njit
def _add_connections(pop: Any, row: int, model: Any, power: float, rng: Any,
                     removed: Any) -> bool:  # fmt: skip
    """Add each valid model gene the genome lacks with probability p·power, in innovation
    order, weight N(μ, σ); validity is taken again after each addition."""
    count, mean, order, sizes = model[COUNT], model[MEAN], model[ORDER], model[SIZES]
    src, dst = model[PAIR_SRC], model[PAIR_DST]
    n = pop[CONN_COUNT][row]
    inn = pop[INN][row]
    held = set()
    for g in range(n):
        held.add(inn[g])
    for i in removed:
        held.add(i)  # pairs removed by this same call are not added back
    candidates = [i for i in order[: sizes[SEEN]] if i not in held and count[i] > 0]
    if len(candidates) == 0:
        return False
    candidates.sort()
    ids = pop[NODE_ID][row]
    free = _valid(pop, row)
    added = False
    for i in candidates:
        m = pop[NODE_COUNT][row]
        a, b = find(ids, m, src[i]), find(ids, m, dst[i])
        if a < 0 or b < 0 or not free[a, b]:
            continue
        if rng.random() >= _existence(model, i) * power:
            continue
        weight = mean[i] + _deviation(model, i) * rng.standard_normal()
        g = pop[CONN_COUNT][row]
        pop[INN][row, g], pop[SRC][row, g], pop[DST][row, g] = i, src[i], dst[i]
        pop[WEIGHT][row, g], pop[ENABLED][row, g] = weight, True
        pop[CONN_COUNT][row] = g + 1
        free = _valid(pop, row)
        added = True
    return added
