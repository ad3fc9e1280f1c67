"""The NEAT genome (direct encoding, thesis §2.8 and §4.2) and its invariants."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Literal, Protocol

import numpy as np

from rtneat.errors import InvalidGenomeError
from rtneat.genome import graph
from rtneat.genome.genes import ACTIVATIONS, ConnectionGene, NodeGene, NodeType


class Marks(Protocol):
    """What builds a genome's genes needs of the innovation registry (`genome.innovation`)."""

    def connection(self, in_node: int, out_node: int) -> int: ...


Mode = Literal["feedforward", "recurrent"]
MODES = ("feedforward", "recurrent")
SOURCES = (NodeType.INPUT, NodeType.BIAS)


class Genome:
    """Node genes in order (inputs, bias, outputs, then hidden) and connection genes by innovation.

    The edge form the layers above build and read; `rtneat.Genome` (`io.jsonio.Genome`) is this
    with a user's conveniences (its JSON file, its network), which live in the layers they need.

    Keying connections by innovation number also keys them by node pair, because the registry maps
    each pair to exactly one innovation: a genome cannot hold two genes for the same pair.
    """

    __slots__ = ("nodes", "connections", "mode", "fitness")

    def __init__(
        self,
        nodes: dict[int, NodeGene],
        connections: dict[int, ConnectionGene],
        mode: Mode = "feedforward",
        fitness: float | None = None,
    ) -> None:
        self.nodes = nodes
        self.connections = connections
        self.mode = mode
        self.fitness = fitness

    def copy(self) -> Genome:
        """A copy that shares the immutable genes; mutating the copy never touches the original."""
        return type(self)(dict(self.nodes), dict(self.connections), self.mode, self.fitness)

    @property
    def input_ids(self) -> list[int]:
        return [n.id for n in self.nodes.values() if n.type == NodeType.INPUT]

    @property
    def output_ids(self) -> list[int]:
        return [n.id for n in self.nodes.values() if n.type == NodeType.OUTPUT]

    @property
    def hidden_ids(self) -> list[int]:
        return [n.id for n in self.nodes.values() if n.type == NodeType.HIDDEN]

    def pairs(self) -> set[tuple[int, int]]:
        return {(c.in_node, c.out_node) for c in self.connections.values()}

    def pairs_in_order(self) -> list[tuple[int, int]]:
        """Each connection gene's (in, out) pair, in gene order."""
        return [(c.in_node, c.out_node) for c in self.connections.values()]

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Genome)
            and self.mode == other.mode
            and self.nodes == other.nodes
            and self.connections == other.connections
            and self.fitness == other.fitness
        )

    def __repr__(self) -> str:
        enabled = sum(c.enabled for c in self.connections.values())
        return (
            f"Genome({self.mode}, {len(self.nodes)} nodes, {len(self.connections)} connections "
            f"({enabled} enabled), fitness={self.fitness})"
        )


def initial_genome(
    num_inputs: int,
    num_outputs: int,
    registry: Marks,
    rng: np.random.Generator,
    *,
    connected: bool,
    weight_mean: float = 0.0,
    weight_dev: float = 1.0,
    weight_distribution: Literal["normal", "uniform"] = "normal",
    weight_bound: float = 0.0,
    activation: str = "sigmoid",
    response: float = 1.0,
    mode: Mode = "feedforward",
) -> Genome:
    """A minimal genome: inputs, one bias node and outputs, empty or fully connected.

    Ids are fixed by position: inputs `0..n-1`, bias `n`, outputs `n+1..n+m`, so every genome of a
    run agrees on them. Fully connected wires every input and the bias to every output with weights
    of mean `weight_mean` and standard deviation `weight_dev`, from a normal or a uniform
    distribution (U(mean ± √3·dev)), clamped to ±weight_bound when it is not 0.
    """
    nodes: dict[int, NodeGene] = {}
    for i in range(num_inputs):
        nodes[i] = NodeGene(i, NodeType.INPUT, "identity", 1.0)
    bias = num_inputs
    nodes[bias] = NodeGene(bias, NodeType.BIAS, "identity", 1.0)
    outputs = range(num_inputs + 1, num_inputs + 1 + num_outputs)
    for o in outputs:
        nodes[o] = NodeGene(o, NodeType.OUTPUT, activation, response)
    connections: dict[int, ConnectionGene] = {}
    if connected:
        for o in outputs:
            for i in range(num_inputs + 1):
                inn = registry.connection(i, o)
                w = initial_weight(rng, weight_mean, weight_dev, weight_distribution)
                if weight_bound > 0:
                    w = min(max(w, -weight_bound), weight_bound)
                connections[inn] = ConnectionGene(inn, i, o, w, True)
    return Genome(nodes, connections, mode)


def initial_weight(
    rng: np.random.Generator, mean: float, dev: float, distribution: Literal["normal", "uniform"]
) -> float:
    """One initial weight of mean `mean` and standard deviation `dev`."""
    if distribution == "uniform":
        half = math.sqrt(3.0) * dev
        return float(rng.uniform(mean - half, mean + half))
    return float(rng.normal(mean, dev))


def first_hidden_id(num_inputs: int, num_outputs: int) -> int:
    return num_inputs + 1 + num_outputs


def node_positions(
    nodes: Iterable[int], edges: Iterable[tuple[int, int]]
) -> tuple[list[int], np.ndarray, np.ndarray]:
    """The node ids in order, and each edge's ends as positions in that order (the arrays the
    graph toolkit, `genome.graph`, works on)."""
    ids = list(nodes)
    position = {node: k for k, node in enumerate(ids)}
    pairs = list(edges)
    sp = np.array([position[a] for a, _ in pairs], dtype=np.int64)
    dp = np.array([position[b] for _, b in pairs], dtype=np.int64)
    return ids, sp, dp


def topological_order(nodes: Iterable[int], edges: Iterable[tuple[int, int]]) -> list[int] | None:
    """Kahn's order of `nodes` under `edges` (`graph.topological_order`: ties broken by node
    order), or None if cyclic."""
    ids, sp, dp = node_positions(nodes, edges)
    order = graph.topological_order(sp, dp, len(ids))
    return None if len(order) < len(ids) else [ids[k] for k in order.tolist()]


def valid_new_pairs(genome: Genome) -> list[tuple[int, int]]:
    """Every pair add-connection may join (`graph.free_pair_matrix`): not yet connected and
    legal for the genome's mode.

    Feed-forward: the target is hidden or output, the source is not an output, and the new edge
    closes no cycle over all genes. Recurrent: any target but an input or bias (self-loops too).
    Pairs come source by source in node order, each source's targets in node order.
    """
    recurrent = genome.mode == "recurrent"
    ids, sp, dp = node_positions(genome.nodes, genome.pairs_in_order())
    if not recurrent and len(graph.topological_order(sp, dp, len(ids))) < len(ids):
        raise InvalidGenomeError("feed-forward genome has a cycle")
    kinds = [n.type for n in genome.nodes.values()]
    can_source = np.array([recurrent or k != NodeType.OUTPUT for k in kinds], dtype=np.bool_)
    can_target = np.array([k not in SOURCES for k in kinds], dtype=np.bool_)
    free = graph.free_pair_matrix(can_source, can_target, sp, dp, recurrent)
    return [(ids[k], ids[b]) for k, b in zip(*np.nonzero(free), strict=True)]


def validate_genome(genome: Genome) -> None:
    """Raise InvalidGenomeError unless every genome invariant of SPEC §1 holds."""
    if genome.mode not in MODES:
        raise InvalidGenomeError(f"mode {genome.mode!r} is not one of {', '.join(MODES)}")
    types = [n.type for n in genome.nodes.values()]
    if types.count(NodeType.BIAS) != 1:
        raise InvalidGenomeError(
            f"a genome needs exactly one bias node, found {types.count(NodeType.BIAS)}"
        )
    if NodeType.OUTPUT not in types:
        raise InvalidGenomeError("a genome needs at least one output node")
    for key, node in genome.nodes.items():
        if key != node.id:
            raise InvalidGenomeError(f"node stored under id {key} has id {node.id}")
        if node.activation not in ACTIVATIONS:
            raise InvalidGenomeError(
                f"node {node.id}: activation {node.activation!r} is not one of {', '.join(ACTIVATIONS)}"
            )
        if not np.isfinite(node.response):
            raise InvalidGenomeError(f"node {node.id}: response {node.response} is not finite")
    pairs: set[tuple[int, int]] = set()
    for key, c in genome.connections.items():
        if key != c.innovation:
            raise InvalidGenomeError(f"connection stored under innovation {key} has {c.innovation}")
        for end in (c.in_node, c.out_node):
            if end not in genome.nodes:
                raise InvalidGenomeError(f"connection {c.innovation} refers to missing node {end}")
        pair = (c.in_node, c.out_node)
        if pair in pairs:
            raise InvalidGenomeError(f"two connection genes join node {pair[0]} to node {pair[1]}")
        pairs.add(pair)
        if genome.nodes[c.out_node].type in SOURCES:
            raise InvalidGenomeError(
                f"connection {c.innovation} enters input/bias node {c.out_node}"
            )
        if not np.isfinite(c.weight):
            raise InvalidGenomeError(f"connection {c.innovation}: weight {c.weight} is not finite")
        if genome.mode == "feedforward":
            if genome.nodes[c.in_node].type == NodeType.OUTPUT:
                raise InvalidGenomeError(
                    f"connection {c.innovation} leaves output node {c.in_node}"
                )
            if c.in_node == c.out_node:
                raise InvalidGenomeError(f"connection {c.innovation} is a self-loop")
    if genome.mode == "feedforward" and topological_order(genome.nodes, pairs) is None:
        raise InvalidGenomeError("feed-forward genome has a cycle among its connection genes")
