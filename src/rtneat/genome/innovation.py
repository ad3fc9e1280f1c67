"""The run-wide innovation registry: historical marking (thesis §4.5.1, Stanley 2002 §3.2).

The same structure gets the same mark in every genome of the run: connecting `(a, b)` anywhere
gives the same innovation, and splitting `(a, b)` gives the same node id (unless the genome
already holds that id, see `split_node`). Two numba typed dicts keyed by `a * PAIR_BASE + b`
(insertion order kept, so the JSON form lists pairs in first-seen order), and the two counters.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rtneat.jit import Compiled, jit, numba_module
from rtneat.structs import Struct, struct

numba = numba_module()
types = numba.types
Dict = numba.typed.Dict

# A node pair (a, b) as one int64 key, a * 2**32 + b (node ids are below 2**31).
PAIR_BASE = 2**32


@struct
class Registry(Struct):
    """The run-wide innovation registry (historical marking, thesis §4.5.1, Stanley 2002 §3.2):
    the same node pair gets the same innovation and the same split the same node id in every
    genome of the run. `next_node[0]`, `next_innovation[0]`: the next ids to hand out."""

    connections: Any
    splits: Any
    next_node: np.ndarray
    next_innovation: np.ndarray

    def connection(self, in_node: int, out_node: int) -> int:
        """The pair's innovation (for `Genome` builders at the edge, as `initial_genome`).

        Called through one `Compiled` entry: every registry has the same numba type, and the
        dispatcher's typing of its typed dicts costs about a millisecond a call (seconds for an
        initial population of 150 fully connected genomes)."""
        return int(_CONNECTION(self, in_node, out_node))


def new_registry(next_node: int) -> Registry:
    """An empty registry whose first new node id is `next_node` (after the fixed nodes)."""
    return registry_from_dict(
        {"next_node": next_node, "next_innovation": 0, "connections": [], "splits": []}
    )


def registry_to_dict(registry: Registry) -> dict[str, Any]:
    """The JSON form (pairs in first-seen order)."""
    return {
        "next_node": int(registry.next_node[0]),
        "next_innovation": int(registry.next_innovation[0]),
        "connections": _pairs(registry.connections),
        "splits": _pairs(registry.splits),
    }


def registry_from_dict(data: dict[str, Any]) -> Registry:
    return Registry(
        _typed(data["connections"]),
        _typed(data["splits"]),
        np.array([int(data["next_node"])], dtype=np.int64),
        np.array([int(data["next_innovation"])], dtype=np.int64),
    )


def _typed(triples: list[list[int]]) -> Any:
    keys = np.array([int(a) * PAIR_BASE + int(b) for a, b, _ in triples], dtype=np.int64)
    values = np.array([int(v) for _, _, v in triples], dtype=np.int64)
    return _dict_from_arrays(keys, values)


def _pairs(typed: Any) -> list[list[int]]:
    keys, values = _dict_to_arrays(typed)
    firsts, seconds = np.divmod(keys, PAIR_BASE)
    return [list(t) for t in zip(firsts.tolist(), seconds.tolist(), values.tolist(), strict=True)]


@jit
def _dict_from_arrays(keys: np.ndarray, values: np.ndarray) -> Any:
    typed = Dict.empty(key_type=types.int64, value_type=types.int64)
    for k in range(keys.shape[0]):
        typed[keys[k]] = values[k]
    return typed


@jit
def _dict_to_arrays(typed: Any) -> tuple[np.ndarray, np.ndarray]:
    keys = np.empty(len(typed), dtype=np.int64)
    values = np.empty(len(typed), dtype=np.int64)
    k = 0
    for key, value in typed.items():
        keys[k] = key
        values[k] = value
        k += 1
    return keys, values


@jit
def connection_innovation(registry: Registry, a: int, b: int) -> int:
    """The pair's innovation number, assigned at its first appearance in the run."""
    key = a * PAIR_BASE + b
    known = registry.connections.get(key, -1)  # one lookup, not `in` then `[]`
    if known >= 0:
        return known
    innovation = registry.next_innovation[0]
    registry.connections[key] = innovation
    registry.next_innovation[0] = innovation + 1
    return innovation


@jit
def split_node(registry: Registry, a: int, b: int, taken: np.ndarray) -> int:
    """The node id for splitting the pair; a fresh id (not recorded) if the genome already
    holds the recorded one (`taken`: its node ids)."""
    key = a * PAIR_BASE + b
    if key not in registry.splits:
        node = fresh_node(registry)
        registry.splits[key] = node
        return node
    node = registry.splits[key]
    for held in taken:
        if held == node:
            return fresh_node(registry)
    return node


@jit
def fresh_node(registry: Registry) -> int:
    node = registry.next_node[0]
    registry.next_node[0] = node + 1
    return node


_CONNECTION = Compiled(connection_innovation)
