"""A genome's network straight from its store row, in compiled code: `rtneat.Network`.

`row_net(store, row, recurrent)` lays out the genome in `row` as a `RowNet` (an evaluation
order from `genome.graph`, each node's enabled incoming genes in gene order), and `net_values` evaluates it on a
batch of input rows in one fixed order of floating-point operations: inputs take their row's
values (the j-th input node in node order reads column j), bias 1.0, and every other node is
`act(response · total)`, `total` summed from 0.0 over its forward genes in gene order (each
term one product, no fused multiply-add), then in recurrent mode over its back edges, which
read the previous step. The truth-table fitness (eq. 13) and the user's `Network` both use it,
so a Python fitness sees exactly the numbers the built-in scorer computes.

`Network` is the Python face: what a user's fitness receives and `Genome.network()` returns.
It crosses from compiled code to Python as two flat arrays (`pack`), one integer and one float,
because each array argument costs about a microsecond there and a NamedTuple of a dozen costs
twenty; `unpack` gives compiled code its named view back.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rtneat.genome.graph import gene_back_edges, positions, topological_order
from rtneat.genome.store import BIAS, INPUT, OUTPUT, GenomeStore, new_store, put_genome
from rtneat.jit import Compiled, jit
from rtneat.network.kernels import activate, bounded

if TYPE_CHECKING:
    from rtneat.genome.genome import Genome


class RowNet(NamedTuple):
    """A network over its local nodes 0..count-1 (the row's node order)."""

    order: np.ndarray  # the nodes other than inputs and bias, in evaluation order
    in_start: np.ndarray  # node n's forward genes are src/weight[in_start[n]:in_start[n + 1]]
    src: np.ndarray
    weight: np.ndarray
    back_start: np.ndarray  # recurrent: back edges, read from the previous step, likewise
    back_src: np.ndarray
    back_weight: np.ndarray
    activation: np.ndarray  # per node: activation code and response
    response: np.ndarray
    input_nodes: np.ndarray  # the input, output and bias nodes, each in node order
    output_nodes: np.ndarray
    bias_nodes: np.ndarray
    cyclic: bool  # a feed-forward genome whose enabled genes close a cycle (no order exists)


@jit
def _by_target(sp: np.ndarray, dp: np.ndarray, weight: np.ndarray, count: int) -> Any:
    """Edges `sp[e] → dp[e]` (weight `weight[e]`) grouped by target, each group in edge
    order: node n's are `src[start[n]:start[n + 1]]`, `w[...]` (`graph.adjacency` of the
    targets, a counting sort)."""
    start = np.zeros(count + 1, dtype=np.int64)
    for e in range(dp.shape[0]):
        start[dp[e] + 1] += 1
    for n in range(count):
        start[n + 1] += start[n]
    fill = start[:-1].copy()
    src = np.empty(dp.shape[0], dtype=np.int64)
    w = np.empty(dp.shape[0], dtype=np.float64)
    for e in range(dp.shape[0]):
        j = fill[dp[e]]
        src[j], w[j] = sp[e], weight[e]
        fill[dp[e]] += 1
    return start, src, w


@jit(inline=True)
def _nodes_of(kinds: np.ndarray, code: int) -> np.ndarray:
    """The positions of the nodes of one type, in node order."""
    n = 0
    for t in kinds:
        if t == code:
            n += 1
    found = np.empty(n, dtype=np.int64)
    n = 0
    for k in range(kinds.shape[0]):
        if kinds[k] == code:
            found[n] = k
            n += 1
    return found


@jit
def row_net(store: GenomeStore, row: int, recurrent: bool) -> RowNet:
    """The network of the genome in `row`: enabled genes only; in recurrent mode the back
    edges (`graph.gene_back_edges`) apart, so the forward part always has an order. (Built
    with few arrays: a child is laid out at every birth.)"""
    total_genes, count = store.conn_count[row], store.node_count[row]
    genes = slice(0, total_genes)
    src_ids, dst_ids = store.src[row, genes], store.dst[row, genes]
    enabled, weight = store.enabled[row, genes], store.weight[row, genes]
    back = (
        gene_back_edges(store.inn[row, genes], src_ids, dst_ids, enabled)
        if recurrent
        else np.zeros(total_genes, dtype=np.bool_)
    )
    ids = store.node_id[row, :count]
    kinds = store.node_type[row, :count]
    sp, dp = positions(ids, src_ids), positions(ids, dst_ids)
    forwards = backs = 0
    for g in range(total_genes):
        if enabled[g] and back[g]:
            backs += 1
        elif enabled[g]:
            forwards += 1
    # The forward and the back edges (node positions, weights), each in gene order.
    fsp, fdp = np.empty(forwards, np.int64), np.empty(forwards, np.int64)
    bsp, bdp = np.empty(backs, np.int64), np.empty(backs, np.int64)
    fw, bw = np.empty(forwards), np.empty(backs)
    f = b = 0
    for g in range(total_genes):
        if enabled[g] and not back[g]:
            fsp[f], fdp[f], fw[f] = sp[g], dp[g], weight[g]
            f += 1
        elif enabled[g]:
            bsp[b], bdp[b], bw[b] = sp[g], dp[g], weight[g]
            b += 1
    in_start, in_src, in_weight = _by_target(fsp, fdp, fw, count)
    back_start, back_src, back_weight = _by_target(bsp, bdp, bw, count)
    order = topological_order(fsp, fdp, count)
    evaluated = np.empty(order.shape[0], dtype=np.int64)
    k = 0
    for n in order:
        if kinds[n] != INPUT and kinds[n] != BIAS:
            evaluated[k] = n
            k += 1
    return RowNet(
        evaluated[:k],
        in_start,
        in_src,
        in_weight,
        back_start,
        back_src,
        back_weight,
        store.node_act[row, :count].copy(),
        store.node_resp[row, :count].copy(),
        _nodes_of(kinds, INPUT),
        _nodes_of(kinds, OUTPUT),
        _nodes_of(kinds, BIAS),
        order.shape[0] != count,
    )


@jit
def net_values(net: RowNet, inputs: np.ndarray, previous: np.ndarray, stateful: bool) -> Any:
    """Every node's value for each input row, `[rows, count]` (the module's order of
    operations). `stateful` (recurrent mode): back edges read `previous[rows, count]` and
    every value is kept within ±RECURRENT_BOUND; otherwise back edges are left out, as if they
    read zeros (a term `w · 0.0` never changes a sum begun at +0.0)."""
    rows = inputs.shape[0]
    count = net.activation.shape[0]
    values = np.zeros((rows, count), dtype=np.float64)
    for r in range(rows):
        for j in range(net.input_nodes.shape[0]):
            values[r, net.input_nodes[j]] = inputs[r, j]
        for n in net.bias_nodes:
            values[r, n] = 1.0
    for n in net.order:
        code, response = net.activation[n], net.response[n]
        for r in range(rows):
            total = 0.0
            for i in range(net.in_start[n], net.in_start[n + 1]):
                total += net.weight[i] * values[r, net.src[i]]
            if stateful:
                for i in range(net.back_start[n], net.back_start[n + 1]):
                    total += net.back_weight[i] * previous[r, net.back_src[i]]
                values[r, n] = bounded(activate(code, response * total))
            else:
                values[r, n] = activate(code, response * total)
    return values


# -- crossing into Python: two flat arrays ------------------------------------------------

_SIZES = 9  # the leading entries of `ints`: the count of each array below, in this order


@jit
def pack(net: RowNet) -> Any:
    """`net` as (ints, floats): counts, then order, in_start, src, back_start, back_src,
    activation, input, output and bias nodes; weights, back weights and responses."""
    int_parts = (
        net.order,
        net.in_start,
        net.src,
        net.back_start,
        net.back_src,
        net.activation,
        net.input_nodes,
        net.output_nodes,
        net.bias_nodes,
    )
    total = _SIZES + 1
    for part in int_parts:
        total += part.shape[0]
    ints = np.empty(total, dtype=np.int64)
    at = _SIZES + 1
    k = 0
    for part in int_parts:
        ints[k] = part.shape[0]
        ints[at : at + part.shape[0]] = part
        at += part.shape[0]
        k += 1
    ints[_SIZES] = 1 if net.cyclic else 0
    floats = np.concatenate((net.weight, net.back_weight, net.response))
    return ints, floats


@jit
def unpack(ints: np.ndarray, floats: np.ndarray) -> RowNet:
    """The `RowNet` that `pack` flattened (views, no copies)."""
    starts = np.empty(_SIZES + 1, dtype=np.int64)
    starts[0] = _SIZES + 1
    for k in range(_SIZES):
        starts[k + 1] = starts[k] + ints[k]
    edges, backs = ints[2], ints[4]
    count = ints[5]
    return RowNet(
        ints[starts[0] : starts[1]],
        ints[starts[1] : starts[2]],
        ints[starts[2] : starts[3]],
        floats[:edges],
        ints[starts[3] : starts[4]],
        ints[starts[4] : starts[5]],
        floats[edges : edges + backs],
        ints[starts[5] : starts[6]],
        floats[edges + backs : edges + backs + count],
        ints[starts[6] : starts[7]],
        ints[starts[7] : starts[8]],
        ints[starts[8] : starts[9]],
        ints[_SIZES] != 0,
    )


@jit
def row_code(store: GenomeStore, row: int, recurrent: bool) -> Any:
    """`pack(row_net(...))`: the row's network as two flat arrays."""
    return pack(row_net(store, row, recurrent))


@jit
def activate_code(ints: np.ndarray, floats: np.ndarray, inputs: np.ndarray,
                  previous: np.ndarray, stateful: bool) -> Any:  # fmt: skip
    """(outputs[rows, m], values[rows, count]) of the packed network on `inputs[rows, k]`."""
    net = unpack(ints, floats)
    values = net_values(net, inputs, previous, stateful)
    outputs = np.empty((inputs.shape[0], net.output_nodes.shape[0]), dtype=np.float64)
    for r in range(inputs.shape[0]):
        for j in range(net.output_nodes.shape[0]):
            outputs[r, j] = values[r, net.output_nodes[j]]
    return outputs, values


_activate = Compiled(activate_code)  # one signature for every network: typed once
_row_code = Compiled(row_code)


class Network:
    """A genome's network: `activate(rows)` maps `(n, inputs)` to `(n, outputs)` (float64).

    Feed-forward networks are stateless. A recurrent network keeps each row's node values
    from one call to the next (row i continues row i; back edges read the previous call, and
    values stay within ±2**20 as in the population evaluator); `reset()` zeros that state, and
    a call with a different number of rows starts from zeros. The numbers are those of the
    truth-table scorer: one fixed order of operations, libm's `exp`.
    """

    __slots__ = ("_ints", "_floats", "inputs", "outputs", "recurrent", "_state")

    def __init__(self, ints: NDArray[np.int64], floats: NDArray[np.float64], recurrent: bool):
        self._ints, self._floats = ints, floats
        self.inputs = int(ints[6])
        self.outputs = int(ints[7])
        self.recurrent = recurrent
        self._state = np.zeros((0, 0))

    @classmethod
    def from_genome(cls, genome: Genome) -> Network:
        recurrent = genome.mode == "recurrent"
        genes, nodes = max(1, len(genome.connections)), max(1, len(genome.nodes))
        store = put_genome(new_store(1, genes, nodes), 0, genome)
        ints, floats = _row_code(store, 0, recurrent)
        if code_cyclic(ints):
            raise ValueError("a feed-forward genome whose enabled genes form a cycle")
        return cls(ints, floats, recurrent)

    @classmethod
    def from_row(cls, store: GenomeStore, row: int, recurrent: bool) -> Network:
        ints, floats = _row_code(store, row, recurrent)
        return cls(ints, floats, recurrent)

    def activate(self, rows: ArrayLike) -> NDArray[np.float64]:
        """Outputs for each input row: `(n, inputs)` → `(n, outputs)`; one row `(inputs,)` →
        `(outputs,)`."""
        x = np.ascontiguousarray(rows, dtype=np.float64)
        single = x.ndim == 1
        if single:
            x = x.reshape(1, -1)
        if x.ndim != 2 or x.shape[1] != self.inputs:
            raise ValueError(
                f"expected input rows of shape (n, {self.inputs}), got {np.shape(rows)}"
            )
        previous = self._state
        if self.recurrent and previous.shape[0] != x.shape[0]:
            previous = np.zeros((x.shape[0], int(self._ints[5])))
        outputs, values = _activate(self._ints, self._floats, x, previous, self.recurrent)
        if self.recurrent:
            self._state = values
        return outputs[0] if single else outputs

    def code(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """Copies of the network's two packed arrays: `Network(*code, recurrent)` rebuilds it."""
        return self._ints.copy(), self._floats.copy()

    def reset(self) -> None:
        """Zero a recurrent network's state (every row starts a new episode)."""
        self._state = np.zeros((0, 0))

    def __repr__(self) -> str:
        kind = "recurrent" if self.recurrent else "feed-forward"
        return f"Network({kind}, {self.inputs} inputs, {self.outputs} outputs)"


@jit(inline=True)
def code_cyclic(ints: np.ndarray) -> bool:
    """Whether the packed network is a feed-forward genome with a cycle (it has no order)."""
    return ints[_SIZES] != 0
