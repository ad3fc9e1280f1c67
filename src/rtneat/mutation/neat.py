"""NEAT mutation (thesis fig. 20, table 2) on one row of a `GenomeStore`, compiled (numba).

The six operators in the thesis's order, each drawing from the run's Generator, and the run's
innovation registry. Dict semantics are kept, as a `Genome` would have them: a gene changed in
place keeps its position, a new gene or node goes last, and a deletion compacts the row keeping
the order of the rest.

New genes and nodes get their marks from the run's registry (`genome.innovation`).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from rtneat.config import MutationConfig
from rtneat.genome.graph import free_pair_matrix, positions
from rtneat.genome.innovation import Registry, connection_innovation, split_node
from rtneat.genome.store import BIAS, HIDDEN, INPUT, OUTPUT, GenomeStore
from rtneat.jit import jit


class MutationParams(NamedTuple):
    """One mutator's probabilities and weight distributions (thesis table 2), as compiled code
    reads them; `hidden_activation` is an `ACTIVATION_CODES` code."""

    add_connection_prob: float
    remove_connection_prob: float
    add_node_prob: float
    remove_node_prob: float
    remove_node_threshold: float
    mutate_state_prob: float
    mutate_weight_prob: float
    perturb_weight_prob: float
    perturb_weight_dev: float
    mutate_weight_mean: float
    mutate_weight_dev: float
    weight_mutation: int  # a `WEIGHT_MUTATIONS` code
    weight_gene_prob: float
    weight_bound: float
    hidden_activation: int
    hidden_response: float
    recurrent: bool


# `MutationConfig.weight_mutation` as compiled code reads it: its position here.
WEIGHT_MUTATIONS = ("one", "each")
EACH_GENE = WEIGHT_MUTATIONS.index("each")


def mutation_params(
    config: MutationConfig, hidden_activation_code: int, hidden_response: float, recurrent: bool
) -> MutationParams:
    """The `MutationParams` of a `[mutation]`-style config section (types fixed, so compiled
    code is typed once)."""
    return MutationParams(
        float(config.add_connection_prob),
        float(config.remove_connection_prob),
        float(config.add_node_prob),
        float(config.remove_node_prob),
        float(config.remove_node_threshold),
        float(config.mutate_state_prob),
        float(config.mutate_weight_prob),
        float(config.perturb_weight_prob),
        float(config.perturb_weight_dev),
        float(config.mutate_weight_mean),
        float(config.mutate_weight_dev),
        WEIGHT_MUTATIONS.index(config.weight_mutation),
        float(config.weight_gene_prob),
        float(config.weight_bound),
        int(hidden_activation_code),
        float(hidden_response),
        bool(recurrent),
    )


# Bit k of `mutate_row`'s result: the k-th operator (thesis fig. 20 order) changed the genome.
OPERATORS = (
    "add_connection",
    "remove_connection",
    "add_node",
    "remove_node",
    "mutate_state",
    "mutate_weight",
)

# The growth bound of one `mutate_row` call: add_connection's gene plus add_node's two genes
# and its node. Every capacity check of the core uses these.
MAX_NEW_GENES = 3
MAX_NEW_NODES = 1


def operator_names(applied: int) -> list[str]:
    """The names in a `mutate_row` bitmask, in order."""
    return [name for k, name in enumerate(OPERATORS) if applied >> k & 1]


@jit
def mutate_row(
    store: GenomeStore, row: int, registry: Registry, rng: Any, params: MutationParams
) -> int:
    """The NEAT mutator (thesis fig. 20) on the genome in `row`: each of the six operators is
    tried with its probability, in order, from six uniforms drawn first. The bitmask of the
    operators that changed it (`OPERATORS`).

    The caller guarantees room for `MAX_NEW_GENES` genes and `MAX_NEW_NODES` nodes after the
    row's counts (the core's capacity checks); nothing is checked here.
    """
    draws = rng.random(6)
    applied = 0
    if draws[0] < params.add_connection_prob and add_connection(store, row, registry, rng, params):
        applied |= 1
    if draws[1] < params.remove_connection_prob and remove_connection(store, row, rng):
        applied |= 2
    if draws[2] < params.add_node_prob and add_node(store, row, registry, rng, params):
        applied |= 4
    if draws[3] < params.remove_node_prob and remove_node(
        store, row, rng, params.remove_node_threshold
    ):
        applied |= 8
    if draws[4] < params.mutate_state_prob and mutate_state(store, row, rng):
        applied |= 16
    if draws[5] < params.mutate_weight_prob and mutate_weight(store, row, rng, params):
        applied |= 32
    return applied


@jit
def add_connection(
    store: GenomeStore, row: int, registry: Registry, rng: Any, params: MutationParams
) -> bool:
    """Connect a pair drawn uniformly from all valid unconnected pairs (thesis §4.2, fig. 17:
    it fails only when none is left), weight from N(mutate_weight_mean, mutate_weight_dev),
    clamped to ±weight_bound."""
    free = free_pairs(store, row, params.recurrent)
    total = np.count_nonzero(free)
    if total == 0:
        return False
    k, b = divmod(nth_true(free.ravel(), int(rng.integers(0, total))), free.shape[1])
    a_id, b_id = store.node_id[row, k], store.node_id[row, b]
    innovation = connection_innovation(registry, a_id, b_id)
    w = bounded(
        rng.normal(params.mutate_weight_mean, params.mutate_weight_dev), params.weight_bound
    )
    append_gene(store, row, innovation, a_id, b_id, w)
    return True


@jit
def remove_connection(store: GenomeStore, row: int, rng: Any) -> bool:
    """Delete a random gene physically, keeping the order of the rest."""
    n = store.conn_count[row]
    if n == 0:
        return False
    keep = np.ones(n, dtype=np.bool_)
    keep[rng.integers(0, n)] = False
    keep_genes(store, row, keep)
    return True


@jit
def add_node(
    store: GenomeStore, row: int, registry: Registry, rng: Any, params: MutationParams
) -> bool:
    """Split a random enabled gene a→b: disable it in place; append h, a→h (1.0), h→b (w),
    both weights clamped to ±weight_bound."""
    n, m = store.conn_count[row], store.node_count[row]
    on = store.enabled[row, :n]
    total = np.count_nonzero(on)
    if total == 0:
        return False
    old = nth_true(on, int(rng.integers(0, total)))
    a, b, w = store.src[row, old], store.dst[row, old], store.weight[row, old]
    node = split_node(registry, a, b, store.node_id[row, :m])
    store.node_id[row, m] = node
    store.node_type[row, m] = HIDDEN
    store.node_act[row, m] = params.hidden_activation
    store.node_resp[row, m] = params.hidden_response
    store.node_count[row] = m + 1
    store.enabled[row, old] = False
    first = connection_innovation(registry, a, node)
    second = connection_innovation(registry, node, b)
    append_gene(store, row, first, a, node, bounded(1.0, params.weight_bound))
    append_gene(store, row, second, node, b, bounded(w, params.weight_bound))
    return True


@jit
def remove_node(store: GenomeStore, row: int, rng: Any, threshold: float) -> bool:
    """Delete a random hidden node with at most `threshold` in+out genes, and those genes."""
    n, m = store.conn_count[row], store.node_count[row]
    ids = store.node_id[row, :m]
    degree = np.zeros(m, dtype=np.int64)
    for p in positions(ids, store.src[row, :n]):
        degree[p] += 1
    for p in positions(ids, store.dst[row, :n]):
        degree[p] += 1
    candidates = (store.node_type[row, :m] == HIDDEN) & (degree <= threshold)
    total = np.count_nonzero(candidates)
    if total == 0:
        return False
    k = nth_true(candidates, int(rng.integers(0, total)))
    node = ids[k]
    node_id, node_type = store.node_id[row], store.node_type[row]
    node_act, node_resp = store.node_act[row], store.node_resp[row]
    for j in range(k, m - 1):
        node_id[j], node_type[j] = node_id[j + 1], node_type[j + 1]
        node_act[j], node_resp[j] = node_act[j + 1], node_resp[j + 1]
    store.node_count[row] = m - 1
    keep = (store.src[row, :n] != node) & (store.dst[row, :n] != node)
    keep_genes(store, row, keep)
    return True


@jit
def mutate_state(store: GenomeStore, row: int, rng: Any) -> bool:
    """Toggle a random gene's enabled flag."""
    n = store.conn_count[row]
    if n == 0:
        return False
    e = rng.integers(0, n)
    store.enabled[row, e] = not store.enabled[row, e]
    return True


@jit
def mutate_weight(store: GenomeStore, row: int, rng: Any, params: MutationParams) -> bool:
    """Mutate one random gene's weight (the thesis), or with `weight_mutation` "each" every gene's,
    each with probability `weight_gene_prob` (Stanley's NEAT), by `new_weight`. Whether any
    weight was drawn anew."""
    n = store.conn_count[row]
    if n == 0:
        return False
    if params.weight_mutation == EACH_GENE:
        changed = False
        for e in range(n):
            if rng.random() < params.weight_gene_prob:
                store.weight[row, e] = new_weight(store.weight[row, e], rng, params)
                changed = True
        return changed
    e = rng.integers(0, n)
    store.weight[row, e] = new_weight(store.weight[row, e], rng, params)
    return True


@jit
def new_weight(w: float, rng: Any, params: MutationParams) -> float:
    """`w` perturbed by N(0, perturb_weight_dev) with probability `perturb_weight_prob`, else
    replaced by N(mutate_weight_mean, mutate_weight_dev); clamped to ±weight_bound."""
    if rng.random() < params.perturb_weight_prob:
        w = w + rng.normal(0.0, params.perturb_weight_dev)
    else:
        w = rng.normal(params.mutate_weight_mean, params.mutate_weight_dev)
    return bounded(w, params.weight_bound)


@jit
def bounded(w: float, bound: float) -> float:
    """`w` clamped to [-bound, bound]; a bound of 0 is none (a weight within it is unchanged)."""
    if bound > 0.0:
        return min(max(w, -bound), bound)
    return w


@jit
def free_pairs(store: GenomeStore, row: int, recurrent: bool) -> np.ndarray:
    """`free[k, b]`: node positions k → b of the row may be joined by a new gene
    (`graph.free_pair_matrix`): feed-forward, the source is not an output; either way the
    target is hidden or an output. Row-major order is `valid_new_pairs`'s order."""
    n, m = store.conn_count[row], store.node_count[row]
    ids, kinds = store.node_id[row, :m], store.node_type[row, :m]
    sp, dp = positions(ids, store.src[row, :n]), positions(ids, store.dst[row, :n])
    can_target = (kinds != INPUT) & (kinds != BIAS)
    can_source = np.ones(m, dtype=np.bool_) if recurrent else kinds != OUTPUT
    return free_pair_matrix(can_source, can_target, sp, dp, recurrent)


@jit
def nth_true(mask: np.ndarray, index: int) -> int:
    """The position of the `index`-th True of the 1-D `mask` (counting from 0; there is one)."""
    seen = 0
    for j in range(mask.shape[0]):
        if mask[j]:
            if seen == index:
                return j
            seen += 1
    return -1


@jit
def append_gene(store: GenomeStore, row: int, innovation: int, a: int, b: int, w: float) -> None:
    """Append an enabled gene; its innovation is a new key of the genome, as a dict appends it.

    New, because the registry gives each pair one innovation, and a new gene's pair is either
    unconnected in the genome or touches a node new to it.
    """
    n = store.conn_count[row]
    store.inn[row, n] = innovation
    store.src[row, n] = a
    store.dst[row, n] = b
    store.weight[row, n] = w
    store.enabled[row, n] = True
    store.conn_count[row] = n + 1


@jit
def keep_genes(store: GenomeStore, row: int, keep: np.ndarray) -> None:
    """Delete the genes not in `keep` (one flag per gene), compacting the rest in order."""
    inn, src, dst = store.inn[row], store.src[row], store.dst[row]
    weight, enabled = store.weight[row], store.enabled[row]
    n = 0
    for e in range(keep.shape[0]):
        if keep[e]:
            inn[n], src[n], dst[n], weight[n], enabled[n] = (
                inn[e],
                src[e],
                dst[e],
                weight[e],
                enabled[e],
            )
            n += 1
    store.conn_count[row] = n
