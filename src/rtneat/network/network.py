"""One genome's network on a batch of input rows: `rtneat.Network`, and the truth-table fitness.

`node_values(layout, inputs, previous, stateful)` evaluates a `Layout` (`network.layout`) in one
fixed order of floating-point operations: inputs take their row's values (the j-th input node in
node order reads column j), bias 1.0, and every other node is `act(response · total)`, `total`
summed from 0.0 over its forward genes in gene order (each term one product, no fused
multiply-add), then in recurrent mode over its back edges, which read the previous step. The
truth-table fitness (eq. 13) and the user's `Network` both use it, so a Python fitness sees
exactly the numbers the built-in scorer computes.

`Network` is the Python face: what a user's fitness receives and `Genome.network()` returns.
It crosses from compiled code to Python as two flat arrays (`pack`), one integer and one float,
because each array argument costs about a microsecond there; `unpack` gives compiled code its
`Layout` back.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rtneat.genome.store import ACTIVATION_CODES, GenomeStore, new_store, put_genome
from rtneat.jit import Compiled, jit
from rtneat.network.activations import activate, bounded
from rtneat.network.layout import Layout, row_layout

if TYPE_CHECKING:
    from rtneat.genome.genome import Genome


@jit
def node_values(net: Layout, inputs: np.ndarray, previous: np.ndarray, stateful: bool) -> Any:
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

_SIZES = 10  # the leading entries of `ints`: the count of each array below, in this order


@jit
def pack(net: Layout) -> Any:
    """`net` as (ints, floats): counts, the cyclic flag, then order, level, in_start, src,
    back_start, back_src, activation, input, output and bias nodes; weights, back weights and
    responses."""
    int_parts = (
        net.order,
        net.level,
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
def unpack(ints: np.ndarray, floats: np.ndarray) -> Layout:
    """The `Layout` that `pack` flattened (views, no copies)."""
    starts = np.empty(_SIZES + 1, dtype=np.int64)
    starts[0] = _SIZES + 1
    for k in range(_SIZES):
        starts[k + 1] = starts[k] + ints[k]
    edges, backs, count = ints[3], ints[5], ints[6]
    return Layout(
        ints[starts[0] : starts[1]],
        ints[starts[1] : starts[2]],
        ints[starts[2] : starts[3]],
        ints[starts[3] : starts[4]],
        floats[:edges],
        ints[starts[4] : starts[5]],
        ints[starts[5] : starts[6]],
        floats[edges : edges + backs],
        ints[starts[6] : starts[7]],
        floats[edges + backs : edges + backs + count],
        ints[starts[7] : starts[8]],
        ints[starts[8] : starts[9]],
        ints[starts[9] : starts[10]],
        ints[_SIZES] != 0,
    )


def code_fits(ints: NDArray[np.int64], floats: NDArray[np.float64]) -> bool:
    """Whether (ints, floats) are sized as `pack` writes them (a stored code of another format
    is not)."""
    if len(ints) <= _SIZES or (ints[:_SIZES] < 0).any():
        return False
    counts = ints[:_SIZES].tolist()
    return bool(len(ints) == _SIZES + 1 + sum(counts)
                and len(floats) == counts[3] + counts[5] + counts[6])  # fmt: skip


def check_code(ints: NDArray[np.int64], floats: NDArray[np.float64]) -> None:
    """Raise `ValueError` unless (ints, floats) is a code `pack` could have written: sizes that
    add up, every node index within the network, edge ranges within the edges, known
    activations. (Compiled code reads it unchecked.)"""
    if ints.ndim != 1 or floats.ndim != 1 or not code_fits(ints, floats):
        raise ValueError("not a network's code: its sizes do not add up (use Network.code())")
    counts = ints[:_SIZES].tolist()
    parts, at = [], _SIZES + 1
    for n in counts:
        parts.append(ints[at : at + n])
        at += n
    order, level, in_start, src, back_start, back_src, activation, inp, out, bias = parts
    count, edges, backs = counts[6], counts[3], counts[5]
    within = (order, src, back_src, inp, out, bias)
    if (
        len(level) != count
        or len(in_start) != count + 1
        or len(back_start) != count + 1
        or ints[_SIZES] not in (0, 1)
        or any(len(p) and (p.min() < 0 or p.max() >= count) for p in within)
        or (activation.min(initial=0) < 0 or activation.max(initial=0) >= len(ACTIVATION_CODES))
        or not _ranges(in_start, edges)
        or not _ranges(back_start, backs)
        or not np.isfinite(floats).all()
    ):
        raise ValueError("not a network's code: an index or a range lies outside the network")


def _ranges(start: NDArray[np.int64], total: int) -> bool:
    return bool(start[0] >= 0 and start[-1] <= total and (np.diff(start) >= 0).all())


@jit
def row_code(store: GenomeStore, row: int, recurrent: bool) -> Any:
    """`pack(row_layout(...))`: the row's network as two flat arrays."""
    return pack(row_layout(store, row, recurrent))


@jit
def activate_code(ints: np.ndarray, floats: np.ndarray, inputs: np.ndarray,
                  previous: np.ndarray, stateful: bool) -> Any:  # fmt: skip
    """(outputs[rows, m], values[rows, count]) of the packed network on `inputs[rows, k]`."""
    net = unpack(ints, floats)
    values = node_values(net, inputs, previous, stateful)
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

    __slots__ = ("_ints", "_floats", "_inputs", "_outputs", "_recurrent", "_state")

    def __init__(self, ints: ArrayLike, floats: ArrayLike, recurrent: bool) -> None:
        """A network from its packed code (`code()`), checked first: compiled code trusts
        every index in it, so a code `pack` could not have written raises `ValueError`."""
        ints, floats = np.array(ints, dtype=np.int64), np.array(floats, dtype=np.float64)
        check_code(ints, floats)
        self._set(ints, floats, bool(recurrent))

    @classmethod
    def _trusted(cls, ints: NDArray[np.int64], floats: NDArray[np.float64],
                 recurrent: bool) -> Network:  # fmt: skip
        """A network from a code compiled code just packed (every child's, unchecked)."""
        network = cls.__new__(cls)
        network._set(ints, floats, recurrent)
        return network

    def _set(self, ints: NDArray[np.int64], floats: NDArray[np.float64], recurrent: bool) -> None:
        self._ints, self._floats = ints, floats
        self._inputs = int(ints[7])
        self._outputs = int(ints[8])
        self._recurrent = recurrent
        self._state = np.zeros((0, 0))

    @property
    def inputs(self) -> int:
        return self._inputs

    @property
    def outputs(self) -> int:
        return self._outputs

    @property
    def recurrent(self) -> bool:
        return self._recurrent

    @classmethod
    def from_genome(cls, genome: Genome) -> Network:
        recurrent = genome.mode == "recurrent"
        genes, nodes = max(1, len(genome.connections)), max(1, len(genome.nodes))
        store = put_genome(new_store(1, genes, nodes), 0, genome)
        ints, floats = _row_code(store, 0, recurrent)
        if code_cyclic(ints):
            raise ValueError("a feed-forward genome whose enabled genes form a cycle")
        return cls._trusted(ints, floats, recurrent)

    @classmethod
    def from_row(cls, store: GenomeStore, row: int, recurrent: bool) -> Network:
        ints, floats = _row_code(store, row, recurrent)
        return cls._trusted(ints, floats, recurrent)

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
            previous = np.zeros((x.shape[0], int(self._ints[6])))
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
