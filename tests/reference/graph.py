"""Graph helpers of the reference over `Genome` dicts: adjacency, reachability, back edges."""

from __future__ import annotations

from rtneat.genome.genome import Genome


def successors(genome: Genome) -> dict[int, list[int]]:
    """Outgoing adjacency over *all* connection genes, enabled or not."""
    out: dict[int, list[int]] = {n: [] for n in genome.nodes}
    for c in genome.connections.values():
        out[c.in_node].append(c.out_node)
    return out


def reaches(adjacency: dict[int, list[int]], start: int, target: int) -> bool:
    """Whether a directed path leads from `start` to `target`."""
    if start == target:
        return True
    stack, seen = [start], {start}
    while stack:
        for nxt in adjacency[stack.pop()]:
            if nxt == target:
                return True
            if nxt not in seen:
                seen.add(nxt)
                stack.append(nxt)
    return False


def back_edge_innovations(genome: Genome) -> set[int]:
    """A recurrent genome's back edges: enabled genes in innovation order, each closing a cycle
    among the genes kept before it (a self-loop included)."""
    adjacency: dict[int, list[int]] = {n: [] for n in genome.nodes}
    back = set()
    for c in sorted(genome.connections.values(), key=lambda c: c.innovation):
        if not c.enabled:
            continue
        if reaches(adjacency, c.out_node, c.in_node):
            back.add(c.innovation)
        else:
            adjacency[c.in_node].append(c.out_node)
    return back
