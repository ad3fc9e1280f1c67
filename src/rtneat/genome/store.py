"""The genome store: many genomes as one struct of padded arrays, one row per genome.

A row keeps a genome's connection genes in the order its `Genome.connections` dict keeps them
and its node genes in `nodes` order, so converting in and out is exact (`put_genome`,
`get_genome`) and the compiled core, which works on rows only, hands back the same `Genome`
objects a dict-based NEAT would. `Genome` objects exist only at the edges: what a user builds or
reads, JSON files, plots and the validator.

Node types and activations are stored as codes (`NODE_CODES`, `ACTIVATION_CODES`); a genome's
fitness as a float, NaN for None.
"""

from __future__ import annotations

import numpy as np

from rtneat.genome.genes import ACTIVATIONS, ConnectionGene, NodeGene, NodeType
from rtneat.genome.genome import Genome
from rtneat.jit import jit
from rtneat.structs import Struct, struct

NODE_CODES = {NodeType.INPUT: 0, NodeType.BIAS: 1, NodeType.OUTPUT: 2, NodeType.HIDDEN: 3}
NODE_TYPES = {code: node_type for node_type, code in NODE_CODES.items()}
INPUT, BIAS, OUTPUT, HIDDEN = (NODE_CODES[t] for t in NodeType)
ACTIVATION_CODES = {name: code for code, name in enumerate(ACTIVATIONS)}
ACTIVATION_NAMES = {code: name for name, code in ACTIVATION_CODES.items()}


@struct
class GenomeStore(Struct):
    """Per row r: `conn_count[r]` genes in `inn, src, dst, weight, enabled[r, :conn_count[r]]`,
    `node_count[r]` nodes in `node_id, node_type, node_act, node_resp[r, :node_count[r]]`,
    `fitness[r]`, and eq. 9's view of the genes: innovations and weights sorted by innovation
    (`sorted_inn`, `sorted_weight`) and each gene's rank in that order (`rank`, in gene order)."""

    conn_count: np.ndarray
    inn: np.ndarray
    src: np.ndarray
    dst: np.ndarray
    weight: np.ndarray
    enabled: np.ndarray
    node_count: np.ndarray
    node_id: np.ndarray
    node_type: np.ndarray
    node_act: np.ndarray
    node_resp: np.ndarray
    fitness: np.ndarray
    sorted_inn: np.ndarray
    sorted_weight: np.ndarray
    rank: np.ndarray

    @property
    def rows(self) -> int:
        return int(self.conn_count.shape[0])

    @property
    def gene_capacity(self) -> int:
        return int(self.inn.shape[1])

    @property
    def node_capacity(self) -> int:
        return int(self.node_id.shape[1])


GENE_FIELDS = ("inn", "src", "dst", "weight", "enabled", "sorted_inn", "sorted_weight", "rank")
NODE_FIELDS = ("node_id", "node_type", "node_act", "node_resp")
_DTYPES = {"weight": np.float64, "sorted_weight": np.float64, "node_resp": np.float64}


def new_store(rows: int, genes: int = 32, nodes: int = 16) -> GenomeStore:
    """An empty store of `rows` rows with room for `genes` genes and `nodes` nodes each."""
    arrays: dict[str, np.ndarray] = {}
    for name in GenomeStore._fields:
        dtype = np.bool_ if name == "enabled" else _DTYPES.get(name, np.int64)
        if name in GENE_FIELDS:
            arrays[name] = np.zeros((rows, genes), dtype=dtype)
        elif name in NODE_FIELDS:
            arrays[name] = np.zeros((rows, nodes), dtype=dtype)
        else:
            arrays[name] = np.zeros(rows, dtype=dtype)
    arrays["fitness"] = np.full(rows, np.nan)
    return GenomeStore(**arrays)


def reserve(store: GenomeStore, genes: int, nodes: int) -> GenomeStore:
    """The store with room for at least `genes` genes and `nodes` nodes per row (rows kept);
    widths at least double, so growing is amortised."""
    changes = {}
    if genes > store.gene_capacity:
        width = max(genes, 2 * store.gene_capacity)
        changes.update({n: _widen(getattr(store, n), width) for n in GENE_FIELDS})
    if nodes > store.node_capacity:
        width = max(nodes, 2 * store.node_capacity)
        changes.update({n: _widen(getattr(store, n), width) for n in NODE_FIELDS})
    return store._replace(**changes) if changes else store


def _widen(array: np.ndarray, width: int) -> np.ndarray:
    wide = np.zeros((array.shape[0], width), dtype=array.dtype)
    wide[:, : array.shape[1]] = array
    return wide


def put_genome(store: GenomeStore, row: int, genome: Genome) -> GenomeStore:
    """Write `genome` into `row`; the store, widened if the genome did not fit."""
    genes, nodes = list(genome.connections.values()), list(genome.nodes.values())
    store = reserve(store, len(genes), len(nodes))
    n = len(genes)
    store.conn_count[row] = n
    if n:
        store.inn[row, :n] = [g.innovation for g in genes]
        store.src[row, :n] = [g.in_node for g in genes]
        store.dst[row, :n] = [g.out_node for g in genes]
        store.weight[row, :n] = [g.weight for g in genes]
        store.enabled[row, :n] = [g.enabled for g in genes]
        order = store.inn[row, :n].argsort()
        store.sorted_inn[row, :n] = store.inn[row, order]
        store.sorted_weight[row, :n] = store.weight[row, order]
        store.rank[row, order] = np.arange(n)
    m = len(nodes)
    store.node_count[row] = m
    store.node_id[row, :m] = [g.id for g in nodes]
    store.node_type[row, :m] = [NODE_CODES[g.type] for g in nodes]
    store.node_act[row, :m] = [ACTIVATION_CODES[g.activation] for g in nodes]
    store.node_resp[row, :m] = [g.response for g in nodes]
    store.fitness[row] = np.nan if genome.fitness is None else genome.fitness
    return store


def get_genome(store: GenomeStore, row: int, mode: str = "feedforward") -> Genome:
    """The genome in `row`, equal (`==`, dict order too) to the one put there or its successor."""
    n, m = int(store.conn_count[row]), int(store.node_count[row])
    connections = {
        inn: ConnectionGene(inn, a, b, w, e)
        for inn, a, b, w, e in zip(
            store.inn[row, :n].tolist(),
            store.src[row, :n].tolist(),
            store.dst[row, :n].tolist(),
            store.weight[row, :n].tolist(),
            store.enabled[row, :n].tolist(),
            strict=True,
        )
    }
    nodes = {
        i: NodeGene(i, NODE_TYPES[t], ACTIVATION_NAMES[a], r)
        for i, t, a, r in zip(
            store.node_id[row, :m].tolist(),
            store.node_type[row, :m].tolist(),
            store.node_act[row, :m].tolist(),
            store.node_resp[row, :m].tolist(),
            strict=True,
        )
    }
    fitness = float(store.fitness[row])
    return Genome(nodes, connections, mode, None if np.isnan(fitness) else fitness)  # type: ignore[arg-type]


def store_of(genomes: list[Genome], spare: int = 0) -> GenomeStore:
    """A store holding `genomes` in rows 0.., with `spare` empty rows after them."""
    store = new_store(len(genomes) + spare)
    for row, genome in enumerate(genomes):
        store = put_genome(store, row, genome)
    return store


# -- row operations, compiled ------------------------------------------------------------


# Rows are copied and sorted by explicit loops: a slice assignment between rows of one array
# makes a temporary copy first (numba cannot rule out overlap), and argsort allocates; both
# cost more than the copy itself for genomes of tens of genes.


@jit
def copy_row(source: GenomeStore, row: int, target: GenomeStore, to: int) -> None:
    """Row `to` of store `target` becomes a copy of row `row` of `source` (fitness included)."""
    n = source.conn_count[row]
    target.conn_count[to] = n
    for g in range(n):
        target.inn[to, g] = source.inn[row, g]
        target.src[to, g] = source.src[row, g]
        target.dst[to, g] = source.dst[row, g]
        target.weight[to, g] = source.weight[row, g]
        target.enabled[to, g] = source.enabled[row, g]
        target.sorted_inn[to, g] = source.sorted_inn[row, g]
        target.sorted_weight[to, g] = source.sorted_weight[row, g]
        target.rank[to, g] = source.rank[row, g]
    copy_nodes(source, row, target, to)
    target.fitness[to] = source.fitness[row]


@jit
def copy_nodes(source: GenomeStore, row: int, target: GenomeStore, to: int) -> None:
    m = source.node_count[row]
    target.node_count[to] = m
    for k in range(m):
        target.node_id[to, k] = source.node_id[row, k]
        target.node_type[to, k] = source.node_type[row, k]
        target.node_act[to, k] = source.node_act[row, k]
        target.node_resp[to, k] = source.node_resp[row, k]


@jit
def sort_row(store: GenomeStore, row: int) -> None:
    """Recompute the row's eq. 9 view (`sorted_inn`, `sorted_weight`, `rank`) after a change:
    an insertion sort of the genes by innovation (distinct within a genome), fast on rows
    that are nearly in order already, as most children are."""
    n = store.conn_count[row]
    inn, weight = store.inn[row], store.weight[row]
    sorted_inn, sorted_weight = store.sorted_inn[row], store.sorted_weight[row]
    gene = np.empty(n, dtype=np.int64)  # the gene at each sorted position
    for g in range(n):
        value = inn[g]
        k = g
        while k > 0 and sorted_inn[k - 1] > value:
            sorted_inn[k] = sorted_inn[k - 1]
            sorted_weight[k] = sorted_weight[k - 1]
            gene[k] = gene[k - 1]
            k -= 1
        sorted_inn[k] = value
        sorted_weight[k] = weight[g]
        gene[k] = g
    for k in range(n):
        store.rank[row, gene[k]] = k


@jit(inline=True)
def find(values: np.ndarray, count: int, value: int) -> int:
    """Position of `value` among the first `count` entries, or -1."""
    for k in range(count):
        if values[k] == value:
            return k
    return -1
