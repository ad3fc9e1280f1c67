"""Genomes as rows of padded arrays, for loops compiled end to end (numba).

A `GenomeRows` store holds many genomes, one per row, in the order a `Genome`'s dicts keep
them: connection genes in `connections` order, node genes in `nodes` order. Converting a genome
in and out is exact (`put`, `get`), so a compiled loop over rows can stand in for the Python loop
over `Genome` objects bit for bit, and hand genomes back for checkpoints and reports.

Node types and activations are stored as codes (`NODE_CODES`, `ACTIVATION_CODES`); a genome's
fitness as a float, NaN for None.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rtneat.genome.genes import ACTIVATIONS, ConnectionGene, NodeGene, NodeType
from rtneat.genome.genome import Genome

NODE_CODES = {NodeType.INPUT: 0, NodeType.BIAS: 1, NodeType.OUTPUT: 2, NodeType.HIDDEN: 3}
NODE_TYPES = {code: node_type for node_type, code in NODE_CODES.items()}
ACTIVATION_CODES = {name: code for code, name in enumerate(ACTIVATIONS)}  # kernels' codes
ACTIVATION_NAMES = {code: name for name, code in ACTIVATION_CODES.items()}

# Positions of the arrays in `GenomeRows.arrays()`, the tuple compiled code indexes.
(
    CONN_COUNT,
    INN,
    SRC,
    DST,
    WEIGHT,
    ENABLED,
    NODE_COUNT,
    NODE_ID,
    NODE_TYPE,
    NODE_ACT,
    NODE_RESP,
    FITNESS,
    SORTED_INN,
    SORTED_WEIGHT,
    RANK,
) = range(15)


class GenomeRows:
    """`rows` feed-forward or recurrent genomes with room for `genes` and `nodes` each.

    Per row r: `conn_count[r]` genes in `inn, src, dst, weight, enabled[r, :conn_count[r]]`,
    `node_count[r]` nodes in `node_id, node_type, node_act, node_resp[r, :node_count[r]]`,
    and `fitness[r]`. Compiled code receives the arrays themselves (`arrays()`).
    """

    def __init__(self, rows: int, genes: int = 32, nodes: int = 16) -> None:
        self.conn_count: NDArray[np.int64] = np.zeros(rows, dtype=np.int64)
        self.inn: NDArray[np.int64] = np.zeros((rows, genes), dtype=np.int64)
        self.src: NDArray[np.int64] = np.zeros((rows, genes), dtype=np.int64)
        self.dst: NDArray[np.int64] = np.zeros((rows, genes), dtype=np.int64)
        self.weight: NDArray[np.float64] = np.zeros((rows, genes), dtype=np.float64)
        self.enabled: NDArray[np.bool_] = np.zeros((rows, genes), dtype=np.bool_)
        self.node_count: NDArray[np.int64] = np.zeros(rows, dtype=np.int64)
        self.node_id: NDArray[np.int64] = np.zeros((rows, nodes), dtype=np.int64)
        self.node_type: NDArray[np.int64] = np.zeros((rows, nodes), dtype=np.int64)
        self.node_act: NDArray[np.int64] = np.zeros((rows, nodes), dtype=np.int64)
        self.node_resp: NDArray[np.float64] = np.zeros((rows, nodes), dtype=np.float64)
        self.fitness: NDArray[np.float64] = np.full(rows, np.nan)
        # Eq. 9's view of the genes (as `distance.GeneArrays`): innovations and weights sorted
        # by innovation, and each gene's rank in that order, in gene order.
        self.sorted_inn: NDArray[np.int64] = np.zeros((rows, genes), dtype=np.int64)
        self.sorted_weight: NDArray[np.float64] = np.zeros((rows, genes), dtype=np.float64)
        self.rank: NDArray[np.int64] = np.zeros((rows, genes), dtype=np.int64)

    GENE_ARRAYS = ("inn", "src", "dst", "weight", "enabled", "sorted_inn", "sorted_weight", "rank")
    NODE_ARRAYS = ("node_id", "node_type", "node_act", "node_resp")

    @property
    def rows(self) -> int:
        return int(self.conn_count.shape[0])

    @property
    def gene_capacity(self) -> int:
        return int(self.inn.shape[1])

    @property
    def node_capacity(self) -> int:
        return int(self.node_id.shape[1])

    def arrays(self) -> tuple[np.ndarray, ...]:
        """Every array, in the order compiled code takes them (indexed by `CONN_COUNT`...)."""
        return (
            self.conn_count,
            self.inn,
            self.src,
            self.dst,
            self.weight,
            self.enabled,
            self.node_count,
            self.node_id,
            self.node_type,
            self.node_act,
            self.node_resp,
            self.fitness,
            self.sorted_inn,
            self.sorted_weight,
            self.rank,
        )

    def reserve(self, genes: int, nodes: int) -> None:
        """Make room for at least `genes` genes and `nodes` nodes per row, keeping every row."""
        if genes > self.gene_capacity:
            self._widen(self.GENE_ARRAYS, max(genes, 2 * self.gene_capacity))
        if nodes > self.node_capacity:
            self._widen(self.NODE_ARRAYS, max(nodes, 2 * self.node_capacity))

    def _widen(self, names: tuple[str, ...], width: int) -> None:
        for name in names:
            old = getattr(self, name)
            wide = np.zeros((old.shape[0], width), dtype=old.dtype)
            wide[:, : old.shape[1]] = old
            setattr(self, name, wide)

    def put(self, row: int, genome: Genome) -> None:
        """Write `genome` into `row`, growing the store if it does not fit."""
        genes, nodes = list(genome.connections.values()), list(genome.nodes.values())
        self.reserve(len(genes), len(nodes))
        n = len(genes)
        self.conn_count[row] = n
        if n:
            self.inn[row, :n] = [g.innovation for g in genes]
            self.src[row, :n] = [g.in_node for g in genes]
            self.dst[row, :n] = [g.out_node for g in genes]
            self.weight[row, :n] = [g.weight for g in genes]
            self.enabled[row, :n] = [g.enabled for g in genes]
            order = self.inn[row, :n].argsort()
            self.sorted_inn[row, :n] = self.inn[row, order]
            self.sorted_weight[row, :n] = self.weight[row, order]
            self.rank[row, order] = np.arange(n)
        m = len(nodes)
        self.node_count[row] = m
        self.node_id[row, :m] = [g.id for g in nodes]
        self.node_type[row, :m] = [NODE_CODES[g.type] for g in nodes]
        self.node_act[row, :m] = [ACTIVATION_CODES[g.activation] for g in nodes]
        self.node_resp[row, :m] = [g.response for g in nodes]
        self.fitness[row] = np.nan if genome.fitness is None else genome.fitness

    def get(self, row: int, mode: str = "feedforward") -> Genome:
        """The genome in `row`, equal (`==`) to the one `put` there or its compiled successor."""
        n, m = int(self.conn_count[row]), int(self.node_count[row])
        connections = {
            inn: ConnectionGene(inn, a, b, w, e)
            for inn, a, b, w, e in zip(
                self.inn[row, :n].tolist(),
                self.src[row, :n].tolist(),
                self.dst[row, :n].tolist(),
                self.weight[row, :n].tolist(),
                self.enabled[row, :n].tolist(),
                strict=True,
            )
        }
        nodes = {
            i: NodeGene(i, NODE_TYPES[t], ACTIVATION_NAMES[a], r)
            for i, t, a, r in zip(
                self.node_id[row, :m].tolist(),
                self.node_type[row, :m].tolist(),
                self.node_act[row, :m].tolist(),
                self.node_resp[row, :m].tolist(),
                strict=True,
            )
        }
        fitness = float(self.fitness[row])
        return Genome(nodes, connections, mode, None if np.isnan(fitness) else fitness)  # type: ignore[arg-type]
