"""The EDA mutator: mutation toward a probability model of good genomes (thesis §2.11, §4.4).

The model (`EdaModel`) is a probability vector over connection genes (thesis fig. 14), one entry
per innovation (the run's registry gives each node pair one innovation): how many of the model's
genomes hold it (`count`, so p = count / genomes), and Welford's running mean and M2 of its
weight there; the pair `src`/`dst`, and `order`, the innovations in first-seen order. A gene
exists whether enabled or disabled, and σ is the population deviation (ddof 0).

`eda_mutate_row` moves weights toward the model, w ← N(w + power·(μ − w), power·σ), and with
`structure` lets the existence probabilities remove and add connections.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rtneat.genome.store import GenomeStore, find
from rtneat.jit import jit
from rtneat.mutation.neat import free_pairs, keep_genes
from rtneat.structs import Struct, struct


@struct
class EdaModel(Struct):
    """Per innovation i: `count[i]`, `mean[i]`, `m2[i]`, the pair `src[i]` → `dst[i]`; the first
    `seen[0]` entries of `order` are the innovations seen, first-seen first; `genomes[0]` the
    genomes added."""

    count: np.ndarray
    mean: np.ndarray
    m2: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    order: np.ndarray
    genomes: np.ndarray
    seen: np.ndarray


def new_model(capacity: int) -> EdaModel:
    """An empty model with room for `capacity` innovations."""
    ints = [np.zeros(capacity, dtype=np.int64) for _ in range(3)]
    return EdaModel(
        ints[0], np.zeros(capacity), np.zeros(capacity), ints[1], ints[2],
        np.zeros(capacity, dtype=np.int64), np.zeros(1, dtype=np.int64),
        np.zeros(1, dtype=np.int64),
    )  # fmt: skip


def model_to_dict(model: EdaModel) -> dict[str, Any]:
    """JSON form, in first-seen order; floats round-trip exactly, so a resumed model continues
    bit for bit."""
    genes = []
    for i in model.order[: model.seen[0]].tolist():
        genes.append([int(model.src[i]), int(model.dst[i]), i, int(model.count[i]),
                      float(model.mean[i]), float(model.m2[i])])  # fmt: skip
    return {"genomes": int(model.genomes[0]), "genes": genes}


def model_from_dict(data: dict[str, Any], capacity: int) -> EdaModel:
    genes = data["genes"]
    capacity = max(capacity, 1 + max((int(g[2]) for g in genes), default=0))
    model = new_model(capacity)
    for k, (a, b, i, n, mean, m2) in enumerate(genes):
        i = int(i)
        model.count[i], model.mean[i], model.m2[i] = int(n), float(mean), float(m2)
        model.src[i], model.dst[i], model.order[k] = int(a), int(b), i
    model.genomes[0], model.seen[0] = int(data["genomes"]), len(genes)
    return model


def grow_model(model: EdaModel, capacity: int) -> EdaModel:
    """The same model with room for `capacity` innovations."""
    grown = {}
    for name in ("count", "mean", "m2", "src", "dst", "order"):
        old = getattr(model, name)
        wide = np.zeros(capacity, dtype=old.dtype)
        wide[: old.shape[0]] = old
        grown[name] = wide
    return model._replace(**grown)


@jit
def model_reset(model: EdaModel) -> None:
    """An empty model (`EDAMutator.build_model(reset=True)`)."""
    count, order = model.count, model.order
    for k in range(model.seen[0]):
        count[order[k]] = 0
    model.genomes[0] = 0
    model.seen[0] = 0


@jit
def model_add(pop: GenomeStore, row: int, model: EdaModel) -> None:
    """`EDAModel.add` of the row's genome: Welford updates of its genes in innovation order."""
    count, mean, m2, src, dst, order = (
        model.count,
        model.mean,
        model.m2,
        model.src,
        model.dst,
        model.order,
    )
    model.genomes[0] += 1
    n = pop.conn_count[row]
    inn, g_src, g_dst, weight = pop.inn[row], pop.src[row], pop.dst[row], pop.weight[row]
    for g in np.argsort(inn[:n]):
        i = inn[g]
        if count[i] == 0:
            order[model.seen[0]] = i
            model.seen[0] += 1
            mean[i], m2[i], src[i], dst[i] = 0.0, 0.0, g_src[g], g_dst[g]
        w = weight[g]
        count[i] += 1
        delta = w - mean[i]
        mean[i] += delta / count[i]
        m2[i] += delta * (w - mean[i])


@jit
def _existence(model: EdaModel, i: int) -> float:
    genomes = model.genomes[0]
    return model.count[i] / genomes if genomes else 0.0


@jit
def _deviation(model: EdaModel, i: int) -> float:
    n = model.count[i]
    return math.sqrt(max(model.m2[i], 0.0) / n) if n else 0.0


@jit
def eda_mutate_row(pop: GenomeStore, row: int, model: EdaModel, power: float, structure: bool,
                   recurrent: bool, rng: Any) -> bool:  # fmt: skip
    """`EDAMutator.mutate` of the row's genome; whether it changed. The caller guarantees room
    for every model gene the genome lacks."""
    if power == 0.0 or model.genomes[0] == 0:
        return False
    changed = _mutate_weights(pop, row, model, power, rng)
    if structure:
        removed = _remove_connections(pop, row, model, power, rng)
        changed = changed or removed.shape[0] > 0
        changed = _add_connections(pop, row, model, power, rng, removed, recurrent) or changed
    return changed


@jit
def _mutate_weights(pop: GenomeStore, row: int, model: EdaModel, power: float, rng: Any) -> bool:
    """w ← N(w + power·(μ − w), power·σ) for each gene the model holds, in gene order."""
    count, mean = model.count, model.mean
    n = pop.conn_count[row]
    inn, weight = pop.inn[row], pop.weight[row]
    held = [g for g in range(n) if count[inn[g]] > 0]
    if len(held) == 0:
        return False
    noise = rng.standard_normal(len(held))
    for k, g in enumerate(held):
        i = inn[g]
        loc = weight[g] + power * (mean[i] - weight[g])
        weight[g] = loc + power * _deviation(model, i) * noise[k]
    return True


@jit
def _remove_connections(pop: GenomeStore, row: int, model: EdaModel, power: float, rng: Any) -> Any:
    """Remove each gene with probability (1 − p)·power, in innovation order; the removed ones."""
    n = pop.conn_count[row]
    if n == 0:
        return np.empty(0, dtype=np.int64)
    inn = pop.inn[row]
    draws = rng.random(n)
    keep = np.ones(n, dtype=np.bool_)
    removed = []
    for k, g in enumerate(np.argsort(inn[:n])):
        if draws[k] < (1.0 - _existence(model, inn[g])) * power:
            keep[g] = False
            removed.append(inn[g])
    if len(removed):
        keep_genes(pop, row, keep)
    return np.array(removed, dtype=np.int64)


@jit
def _add_connections(pop: GenomeStore, row: int, model: EdaModel, power: float, rng: Any,
                     removed: Any, recurrent: bool) -> bool:  # fmt: skip
    """Add each valid model gene the genome lacks with probability p·power, in innovation
    order, weight N(μ, σ); validity is taken again after each addition."""
    count, mean, order = model.count, model.mean, model.order
    src, dst = model.src, model.dst
    n = pop.conn_count[row]
    inn = pop.inn[row]
    held = set()
    for g in range(n):
        held.add(inn[g])
    for i in removed:
        held.add(i)  # pairs removed by this same call are not added back
    candidates = [i for i in order[: model.seen[0]] if i not in held and count[i] > 0]
    if len(candidates) == 0:
        return False
    candidates.sort()
    ids = pop.node_id[row]
    free = free_pairs(pop, row, recurrent)
    added = False
    for i in candidates:
        m = pop.node_count[row]
        a, b = find(ids, m, src[i]), find(ids, m, dst[i])
        if a < 0 or b < 0 or not free[a, b]:
            continue
        if rng.random() >= _existence(model, i) * power:
            continue
        weight = mean[i] + _deviation(model, i) * rng.standard_normal()
        g = pop.conn_count[row]
        pop.inn[row, g], pop.src[row, g], pop.dst[row, g] = i, src[i], dst[i]
        pop.weight[row, g], pop.enabled[row, g] = weight, True
        pop.conn_count[row] = g + 1
        free = free_pairs(pop, row, recurrent)
        added = True
    return added
