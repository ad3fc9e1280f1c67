"""Compiled NEAT mutation: `NEATMutator.mutate` on one row of a `GenomeRows` store (numba).

Bit for bit the Python mutator on feed-forward genomes: the same random draws in the same order,
the same genes in the same dict order, the same registry. That lets a compiled rtNEAT loop mutate
rows in place while a run stays identical to one through `Genome` objects. Dict semantics are
kept: a gene changed in place keeps its position, a new gene or node goes last, and a deletion
compacts the row keeping the order of the rest.

The registry is compiled too: two numba typed dicts keyed by `a * PAIR_BASE + b` (insertion order
is kept, as in the Python dicts), `connections` (pair → innovation) and `splits` (pair → node),
and `counters = [next_node, next_innovation]`. `registry_to_typed` and `registry_from_typed`
convert exactly, so `to_dict()` round-trips.

Only import this module when numba is installed (it is a fast path; see `rtneat.jit`).
"""

from __future__ import annotations

import numpy as np
from numba import types
from numba.typed import Dict

from rtneat.config import MutationConfig
from rtneat.genome.genes import NodeType
from rtneat.genome.innovation import InnovationRegistry
from rtneat.genome.rows import NODE_CODES
from rtneat.jit import njit

# Layout of the `params` array (`mutation_params`).
ADD_CONNECTION_PROB = 0
REMOVE_CONNECTION_PROB = 1
ADD_NODE_PROB = 2
REMOVE_NODE_PROB = 3
REMOVE_NODE_THRESHOLD = 4
MUTATE_STATE_PROB = 5
MUTATE_WEIGHT_PROB = 6
PERTURB_WEIGHT_PROB = 7
PERTURB_WEIGHT_DEV = 8
MUTATE_WEIGHT_MEAN = 9
MUTATE_WEIGHT_DEV = 10
HIDDEN_ACTIVATION = 11
HIDDEN_RESPONSE = 12
PARAM_COUNT = 13

# Bit k of `mutate_row`'s result: the k-th operator (thesis fig. 20 order) changed the genome.
OPERATORS = (
    "add_connection",
    "remove_connection",
    "add_node",
    "remove_node",
    "mutate_state",
    "mutate_weight",
)

# Layout of the `counters` array.
NEXT_NODE = 0
NEXT_INNOVATION = 1

# A node pair (a, b) as one int64 key, a * 2**32 + b (node ids are below 2**31).
PAIR_BASE = 2**32

# Most a single `mutate_row` call adds: add_connection's gene plus add_node's two genes and node.
MAX_NEW_GENES = 3
MAX_NEW_NODES = 1

_OUTPUT = NODE_CODES[NodeType.OUTPUT]
_HIDDEN = NODE_CODES[NodeType.HIDDEN]


def mutation_params(
    config: MutationConfig, hidden_activation_code: int, hidden_response: float
) -> np.ndarray:
    """The `params` array of `mutate_row`, in the layout of the constants above."""
    params = np.empty(PARAM_COUNT, dtype=np.float64)
    params[ADD_CONNECTION_PROB] = config.add_connection_prob
    params[REMOVE_CONNECTION_PROB] = config.remove_connection_prob
    params[ADD_NODE_PROB] = config.add_node_prob
    params[REMOVE_NODE_PROB] = config.remove_node_prob
    params[REMOVE_NODE_THRESHOLD] = config.remove_node_threshold
    params[MUTATE_STATE_PROB] = config.mutate_state_prob
    params[MUTATE_WEIGHT_PROB] = config.mutate_weight_prob
    params[PERTURB_WEIGHT_PROB] = config.perturb_weight_prob
    params[PERTURB_WEIGHT_DEV] = config.perturb_weight_dev
    params[MUTATE_WEIGHT_MEAN] = config.mutate_weight_mean
    params[MUTATE_WEIGHT_DEV] = config.mutate_weight_dev
    params[HIDDEN_ACTIVATION] = hidden_activation_code
    params[HIDDEN_RESPONSE] = hidden_response
    return params


def operator_names(applied: int) -> list[str]:
    """The names in a `mutate_row` bitmask, in order, as `NEATMutator.mutate` returns them."""
    return [name for k, name in enumerate(OPERATORS) if applied >> k & 1]


def registry_to_typed(registry: InnovationRegistry) -> tuple[Dict, Dict, np.ndarray]:
    """The registry as `(connections, splits, counters)` for `mutate_row`, in the same order."""
    counters = np.array([registry.next_node, registry.next_innovation], dtype=np.int64)
    return _typed(registry.connections), _typed(registry.splits), counters


def registry_from_typed(
    connections: Dict, splits: Dict, counters: np.ndarray
) -> InnovationRegistry:
    """The `InnovationRegistry` that `registry_to_typed` gave, as `mutate_row` left it."""
    return InnovationRegistry(
        next_node=int(counters[NEXT_NODE]),
        next_innovation=int(counters[NEXT_INNOVATION]),
        connections=_untyped(connections),
        splits=_untyped(splits),
    )


def _typed(pairs: dict[tuple[int, int], int]) -> Dict:
    keys = np.array([a * PAIR_BASE + b for a, b in pairs], dtype=np.int64)
    values = np.array(list(pairs.values()), dtype=np.int64)
    return _dict_from_arrays(keys, values)


def _untyped(typed: Dict) -> dict[tuple[int, int], int]:
    keys, values = _dict_to_arrays(typed)
    firsts, seconds = np.divmod(keys, PAIR_BASE)
    pairs = zip(firsts.tolist(), seconds.tolist(), strict=True)
    return dict(zip(pairs, values.tolist(), strict=True))


@njit
def _dict_from_arrays(keys: np.ndarray, values: np.ndarray) -> Dict:
    typed = Dict.empty(key_type=types.int64, value_type=types.int64)
    for k in range(keys.shape[0]):
        typed[keys[k]] = values[k]
    return typed


@njit
def _dict_to_arrays(typed: Dict) -> tuple[np.ndarray, np.ndarray]:
    keys = np.empty(len(typed), dtype=np.int64)
    values = np.empty(len(typed), dtype=np.int64)
    k = 0
    for key, value in typed.items():
        keys[k] = key
        values[k] = value
        k += 1
    return keys, values


@njit
def mutate_row(
    conn_count: np.ndarray,
    inn: np.ndarray,
    src: np.ndarray,
    dst: np.ndarray,
    weight: np.ndarray,
    enabled: np.ndarray,
    node_count: np.ndarray,
    node_id: np.ndarray,
    node_type: np.ndarray,
    node_act: np.ndarray,
    node_resp: np.ndarray,
    row: int,
    connections: Dict,
    splits: Dict,
    counters: np.ndarray,
    rng: np.random.Generator,
    params: np.ndarray,
) -> int:
    """`NEATMutator.mutate` on the feed-forward genome in `row`; the bitmask of applied operators.

    The arrays are `GenomeRows.arrays()` without `fitness`; `params` is `mutation_params(...)`.
    The caller guarantees room: `MAX_NEW_GENES` free gene slots and `MAX_NEW_NODES` free node
    slots after the row's counts (nothing is checked; writing past the capacity is undefined).
    """
    draws = rng.random(6)
    applied = 0
    if draws[0] < params[ADD_CONNECTION_PROB] and _add_connection(
        conn_count, inn, src, dst, weight, enabled, node_count, node_id, node_type, row,
        connections, counters, rng, params,
    ):  # fmt: skip
        applied |= 1
    if draws[1] < params[REMOVE_CONNECTION_PROB] and _remove_connection(
        conn_count, inn, src, dst, weight, enabled, row, rng
    ):
        applied |= 2
    if draws[2] < params[ADD_NODE_PROB] and _add_node(
        conn_count, inn, src, dst, weight, enabled, node_count, node_id, node_type, node_act,
        node_resp, row, connections, splits, counters, rng, params,
    ):  # fmt: skip
        applied |= 4
    if draws[3] < params[REMOVE_NODE_PROB] and _remove_node(
        conn_count, inn, src, dst, weight, enabled, node_count, node_id, node_type, node_act,
        node_resp, row, rng, params[REMOVE_NODE_THRESHOLD],
    ):  # fmt: skip
        applied |= 8
    if draws[4] < params[MUTATE_STATE_PROB] and _mutate_state(conn_count, enabled, row, rng):
        applied |= 16
    if draws[5] < params[MUTATE_WEIGHT_PROB] and _mutate_weight(
        conn_count, weight, row, rng, params
    ):
        applied |= 32
    return applied


@njit
def _add_connection(
    conn_count: np.ndarray,
    inn: np.ndarray,
    src: np.ndarray,
    dst: np.ndarray,
    weight: np.ndarray,
    enabled: np.ndarray,
    node_count: np.ndarray,
    node_id: np.ndarray,
    node_type: np.ndarray,
    row: int,
    connections: Dict,
    counters: np.ndarray,
    rng: np.random.Generator,
    params: np.ndarray,
) -> bool:
    """Connect a pair drawn uniformly from `valid_new_pairs`, weight from N(mean, dev)."""
    n, m = conn_count[row], node_count[row]
    free = _free_pairs(src[row, :n], dst[row, :n], node_id[row, :m], node_type[row, :m])
    total = np.count_nonzero(free)
    if total == 0:
        return False
    k, b = divmod(_nth_true(free.ravel(), int(rng.integers(0, total))), free.shape[1])
    a_id, b_id = node_id[row, k], node_id[row, b]
    innovation = _connection(connections, counters, a_id, b_id)
    w = rng.normal(params[MUTATE_WEIGHT_MEAN], params[MUTATE_WEIGHT_DEV])
    _append_gene(conn_count, inn, src, dst, weight, enabled, row, innovation, a_id, b_id, w)
    return True


@njit
def _remove_connection(
    conn_count: np.ndarray,
    inn: np.ndarray,
    src: np.ndarray,
    dst: np.ndarray,
    weight: np.ndarray,
    enabled: np.ndarray,
    row: int,
    rng: np.random.Generator,
) -> bool:
    """Delete a random gene, keeping the order of the rest."""
    n = conn_count[row]
    if n == 0:
        return False
    keep = np.ones(n, dtype=np.bool_)
    keep[rng.integers(0, n)] = False
    _keep_genes(conn_count, inn, src, dst, weight, enabled, row, keep)
    return True


@njit
def _add_node(
    conn_count: np.ndarray,
    inn: np.ndarray,
    src: np.ndarray,
    dst: np.ndarray,
    weight: np.ndarray,
    enabled: np.ndarray,
    node_count: np.ndarray,
    node_id: np.ndarray,
    node_type: np.ndarray,
    node_act: np.ndarray,
    node_resp: np.ndarray,
    row: int,
    connections: Dict,
    splits: Dict,
    counters: np.ndarray,
    rng: np.random.Generator,
    params: np.ndarray,
) -> bool:
    """Split a random enabled gene a→b: disable it in place; append h, a→h (1.0), h→b (w)."""
    n, m = conn_count[row], node_count[row]
    on = enabled[row, :n]
    total = np.count_nonzero(on)
    if total == 0:
        return False
    old = _nth_true(on, int(rng.integers(0, total)))
    a, b, w = src[row, old], dst[row, old], weight[row, old]
    node = _split_node(splits, counters, a, b, node_id[row, :m])
    node_id[row, m] = node
    node_type[row, m] = _HIDDEN
    node_act[row, m] = int(params[HIDDEN_ACTIVATION])
    node_resp[row, m] = params[HIDDEN_RESPONSE]
    node_count[row] = m + 1
    enabled[row, old] = False
    first = _connection(connections, counters, a, node)
    second = _connection(connections, counters, node, b)
    _append_gene(conn_count, inn, src, dst, weight, enabled, row, first, a, node, 1.0)
    _append_gene(conn_count, inn, src, dst, weight, enabled, row, second, node, b, w)
    return True


@njit
def _remove_node(
    conn_count: np.ndarray,
    inn: np.ndarray,
    src: np.ndarray,
    dst: np.ndarray,
    weight: np.ndarray,
    enabled: np.ndarray,
    node_count: np.ndarray,
    node_id: np.ndarray,
    node_type: np.ndarray,
    node_act: np.ndarray,
    node_resp: np.ndarray,
    row: int,
    rng: np.random.Generator,
    threshold: float,
) -> bool:
    """Delete a random hidden node with at most `threshold` in+out genes, and those genes."""
    n, m = conn_count[row], node_count[row]
    ids = node_id[row, :m]
    degree = np.zeros(m, dtype=np.int64)
    for p in _positions(ids, src[row, :n]):
        degree[p] += 1
    for p in _positions(ids, dst[row, :n]):
        degree[p] += 1
    candidates = (node_type[row, :m] == _HIDDEN) & (degree <= threshold)
    total = np.count_nonzero(candidates)
    if total == 0:
        return False
    k = _nth_true(candidates, int(rng.integers(0, total)))
    node = ids[k]
    for j in range(k, m - 1):
        node_id[row, j] = node_id[row, j + 1]
        node_type[row, j] = node_type[row, j + 1]
        node_act[row, j] = node_act[row, j + 1]
        node_resp[row, j] = node_resp[row, j + 1]
    node_count[row] = m - 1
    keep = (src[row, :n] != node) & (dst[row, :n] != node)
    _keep_genes(conn_count, inn, src, dst, weight, enabled, row, keep)
    return True


@njit
def _mutate_state(
    conn_count: np.ndarray, enabled: np.ndarray, row: int, rng: np.random.Generator
) -> bool:
    """Toggle a random gene's enabled flag."""
    n = conn_count[row]
    if n == 0:
        return False
    e = rng.integers(0, n)
    enabled[row, e] = not enabled[row, e]
    return True


@njit
def _mutate_weight(
    conn_count: np.ndarray,
    weight: np.ndarray,
    row: int,
    rng: np.random.Generator,
    params: np.ndarray,
) -> bool:
    """Perturb a random weight by N(0, perturb_weight_dev), or replace it by N(mean, dev)."""
    n = conn_count[row]
    if n == 0:
        return False
    e = rng.integers(0, n)
    if rng.random() < params[PERTURB_WEIGHT_PROB]:
        weight[row, e] = weight[row, e] + rng.normal(0.0, params[PERTURB_WEIGHT_DEV])
    else:
        weight[row, e] = rng.normal(params[MUTATE_WEIGHT_MEAN], params[MUTATE_WEIGHT_DEV])
    return True


@njit
def _free_pairs(
    g_src: np.ndarray, g_dst: np.ndarray, ids: np.ndarray, node_types: np.ndarray
) -> np.ndarray:
    """`free[k, b]`: node positions k → b form a pair of `valid_new_pairs` (feed-forward).

    Row-major order over `free` is `valid_new_pairs`'s order: sources in node order, each
    source's targets in node order.
    """
    m = ids.shape[0]
    sp, dp = _positions(ids, g_src), _positions(ids, g_dst)
    blocked = _ancestors(sp, dp, m)  # a→b closes a cycle iff b is an ancestor of a
    for e in range(sp.shape[0]):
        blocked[sp[e], dp[e]] = True  # already connected, enabled or not
    free = np.zeros((m, m), dtype=np.bool_)
    for k in range(m):
        if node_types[k] == _OUTPUT:
            continue
        for b in range(m):
            target = node_types[b] == _OUTPUT or node_types[b] == _HIDDEN
            free[k, b] = target and b != k and not blocked[k, b]
    return free


@njit
def _ancestors(sp: np.ndarray, dp: np.ndarray, m: int) -> np.ndarray:
    """`ancestors[k, b]`: a path leads from node position b to k over the edges `sp[e] → dp[e]`.

    Kahn's order, so a node's ancestors are complete when it is taken. The graph is acyclic
    (feed-forward); a node on a cycle would keep too few ancestors.
    """
    starts, successors = _successors(sp, dp, m)
    indegree = np.zeros(m, dtype=np.int64)
    for b in dp:
        indegree[b] += 1
    ancestors = np.zeros((m, m), dtype=np.bool_)
    stack = np.empty(m, dtype=np.int64)
    top = 0
    for k in range(m):
        if indegree[k] == 0:
            stack[top] = k
            top += 1
    while top > 0:
        top -= 1
        k = stack[top]
        for j in range(starts[k], starts[k + 1]):
            b = successors[j]
            ancestors[b] |= ancestors[k]
            ancestors[b, k] = True
            indegree[b] -= 1
            if indegree[b] == 0:
                stack[top] = b
                top += 1
    return ancestors


@njit
def _successors(sp: np.ndarray, dp: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Adjacency lists: node k's successors are `successors[starts[k]:starts[k + 1]]`."""
    starts = np.zeros(m + 1, dtype=np.int64)
    for a in sp:
        starts[a + 1] += 1
    starts = np.cumsum(starts)
    fill = starts[:-1].copy()
    successors = np.empty(sp.shape[0], dtype=np.int64)
    for e in range(sp.shape[0]):
        successors[fill[sp[e]]] = dp[e]
        fill[sp[e]] += 1
    return starts, successors


@njit
def _positions(ids: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The position in `ids` (distinct node ids) of each of `values` (all present)."""
    order = np.argsort(ids)
    return order[np.searchsorted(ids[order], values)]


@njit
def _nth_true(mask: np.ndarray, index: int) -> int:
    """The position of the `index`-th True of the 1-D `mask` (counting from 0; there is one)."""
    seen = 0
    for j in range(mask.shape[0]):
        if mask[j]:
            if seen == index:
                return j
            seen += 1
    return -1


@njit
def _connection(connections: Dict, counters: np.ndarray, a: int, b: int) -> int:
    """`InnovationRegistry.connection`: the pair's innovation, assigned at its first sight."""
    key = a * PAIR_BASE + b
    if key in connections:
        return connections[key]
    innovation = counters[NEXT_INNOVATION]
    connections[key] = innovation
    counters[NEXT_INNOVATION] = innovation + 1
    return innovation


@njit
def _split_node(splits: Dict, counters: np.ndarray, a: int, b: int, taken: np.ndarray) -> int:
    """`InnovationRegistry.split_node`: a fresh id (not recorded) if the genome has the split's."""
    key = a * PAIR_BASE + b
    if key not in splits:
        node = _fresh_node(counters)
        splits[key] = node
        return node
    node = splits[key]
    if np.any(taken == node):
        return _fresh_node(counters)
    return node


@njit
def _fresh_node(counters: np.ndarray) -> int:
    node = counters[NEXT_NODE]
    counters[NEXT_NODE] = node + 1
    return node


@njit
def _append_gene(
    conn_count: np.ndarray,
    inn: np.ndarray,
    src: np.ndarray,
    dst: np.ndarray,
    weight: np.ndarray,
    enabled: np.ndarray,
    row: int,
    innovation: int,
    a: int,
    b: int,
    w: float,
) -> None:
    """Append an enabled gene; its innovation is a new key of the genome, as a dict appends it.

    New, because the registry gives each pair one innovation, and a new gene's pair is either
    unconnected in the genome or touches a node new to it.
    """
    n = conn_count[row]
    inn[row, n] = innovation
    src[row, n] = a
    dst[row, n] = b
    weight[row, n] = w
    enabled[row, n] = True
    conn_count[row] = n + 1


@njit
def _keep_genes(
    conn_count: np.ndarray,
    inn: np.ndarray,
    src: np.ndarray,
    dst: np.ndarray,
    weight: np.ndarray,
    enabled: np.ndarray,
    row: int,
    keep: np.ndarray,
) -> None:
    """Delete the genes not in `keep` (one flag per gene), compacting the rest in order."""
    n = 0
    for e in range(keep.shape[0]):
        if keep[e]:
            inn[row, n] = inn[row, e]
            src[row, n] = src[row, e]
            dst[row, n] = dst[row, e]
            weight[row, n] = weight[row, e]
            enabled[row, n] = enabled[row, e]
            n += 1
    conn_count[row] = n
