"""The run-wide innovation registry: historical marking (thesis §4.5.1, Stanley 2002 §3.2)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass
class InnovationRegistry:
    """Maps a node pair to its innovation number and a split pair to its new node id.

    The same structure gets the same mark in every genome of the run: connecting `(a, b)` anywhere
    gives the same innovation, and splitting `(a, b)` gives the same node id (unless the genome
    already holds that id, see `split_node`).
    """

    next_node: int
    next_innovation: int = 0
    connections: dict[tuple[int, int], int] = field(default_factory=dict)
    splits: dict[tuple[int, int], int] = field(default_factory=dict)

    def connection(self, in_node: int, out_node: int) -> int:
        """Innovation number of the pair `(in_node, out_node)`, assigned at its first appearance."""
        key = (in_node, out_node)
        innovation = self.connections.get(key)
        if innovation is None:
            innovation = self.next_innovation
            self.connections[key] = innovation
            self.next_innovation += 1
        return innovation

    def split_node(self, in_node: int, out_node: int, taken: dict[int, Any] | set[int]) -> int:
        """Node id for splitting `(in_node, out_node)`; a fresh id if the genome already uses it."""
        key = (in_node, out_node)
        node = self.splits.get(key)
        if node is None:
            node = self.fresh_node()
            self.splits[key] = node
        elif node in taken:
            node = self.fresh_node()
        return node

    def fresh_node(self) -> int:
        node = self.next_node
        self.next_node += 1
        return node

    def to_dict(self) -> dict[str, Any]:
        return {
            "next_node": self.next_node,
            "next_innovation": self.next_innovation,
            "connections": [[a, b, i] for (a, b), i in self.connections.items()],
            "splits": [[a, b, n] for (a, b), n in self.splits.items()],
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> InnovationRegistry:
        return cls(
            next_node=int(data["next_node"]),
            next_innovation=int(data["next_innovation"]),
            connections={(int(a), int(b)): int(i) for a, b, i in data["connections"]},
            splits={(int(a), int(b)): int(n) for a, b, n in data["splits"]},
        )
