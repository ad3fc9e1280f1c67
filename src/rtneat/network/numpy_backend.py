"""The plain-numpy backend of `PopulationNetwork`, for RTNEAT_NO_JIT runs (debugging): the
compiled kernel run as plain Python would loop over every node of every agent.

All N agents' networks live in one value buffer and a few flat tables, grouped by
`(depth level, activation)`. One step evaluates every agent level by level across the whole
population: per group, one gather of source values, one multiply by the weights and one
`np.bincount` sums the weighted inputs of every node of that level, then one activation call. A
brain swap frees the old genome's table rows and writes the new genome's rows into free ones:
O(size of one genome), independent of N. Tables grow by doubling when they run out of free rows.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import DTypeLike, NDArray

from rtneat.genome.genes import NodeType
from rtneat.genome.genome import Genome
from rtneat.genome.store import GenomeStore, get_genome
from rtneat.network.activations import ACTIVATION_FUNCTIONS
from rtneat.network.kernels import RECURRENT_BOUND
from rtneat.network.phenotype import node_order

# Reserved cells of the value buffer: ZERO always holds 0.0 and is what free connection rows read;
# SINK takes the writes of free node rows and is never read by a live connection.
ZERO = 0
SINK = 1
RESERVED = 2


def sigmoid_fast(z: NDArray[np.floating]) -> NDArray[np.floating]:
    """`activations.sigmoid` bit for bit (same operations on the same numbers), in fewer passes.

    Overwrites `z`'s temporaries only; `z` itself is left unchanged.
    """
    e = np.abs(z)
    np.negative(e, out=e)
    np.exp(e, out=e)
    numerator = np.where(z >= 0, 1.0, e)
    e += 1.0
    numerator /= e
    return numerator


FAST_ACTIVATIONS: dict[str, Callable[[NDArray[np.floating]], NDArray[np.floating]]] = {
    "sigmoid": sigmoid_fast
}


class _Table:
    """A growable struct-of-arrays with a stack of free rows; freed rows hold inert fill values."""

    def __init__(self, columns: Mapping[str, tuple[DTypeLike, float]], capacity: int) -> None:
        self.fills = {name: fill for name, (_, fill) in columns.items()}
        self.columns = {
            name: np.full(capacity, fill, dtype=dtype) for name, (dtype, fill) in columns.items()
        }
        self.free: list[int] = list(range(capacity - 1, -1, -1))  # pop() yields ascending rows

    @property
    def capacity(self) -> int:
        return len(next(iter(self.columns.values())))

    @property
    def live(self) -> int:
        return self.capacity - len(self.free)

    def allocate(self, count: int) -> list[int]:
        """`count` free rows, ascending, so a node sums in the order its rows were written."""
        if count > len(self.free):
            self._grow(max(self.capacity, count - len(self.free)))
        rows = self.free[-count:] if count else []
        del self.free[len(self.free) - count :]
        rows.sort()
        return rows

    def release(self, rows: Sequence[int]) -> None:
        if not rows:
            return
        for name, column in self.columns.items():
            column[rows] = self.fills[name]
        self.free.extend(sorted(rows, reverse=True))

    def _grow(self, extra: int) -> None:
        old = self.capacity
        for name, column in self.columns.items():
            tail = np.full(extra, self.fills[name], dtype=column.dtype)
            self.columns[name] = np.concatenate([column, tail])
        # New rows go under the existing free rows' pop order: the lowest new row pops first.
        self.free[:0] = range(old + extra - 1, old - 1, -1)


@dataclass
class _Group:
    """The nodes at one depth level with one activation, and the connections that enter them.

    Node row 0 is a permanent dummy: free connection rows add their 0·value(ZERO) to it, and it
    writes to SINK, so free rows never touch a live node.
    """

    level: int
    activation: str
    function: Callable[[NDArray[np.floating]], NDArray[np.floating]]
    nodes: _Table
    forward: _Table
    back: _Table
    scaled: bool = False  # whether any node ever written here had a response other than 1


@dataclass
class _Brain:
    """What one slot owns, so a swap can free exactly it."""

    hidden: list[int] = field(default_factory=list)  # value-buffer cells of the hidden nodes
    rows: list[tuple[_Group, list[int], list[int], list[int]]] = field(default_factory=list)


def node_levels(genome: Genome, order: list[int], back: set[int]) -> dict[int, int]:
    """Depth of every node: inputs and bias 0, any other node 1 + its deepest forward source.

    Nodes of one level never feed each other, so a whole level is evaluated at once.
    """
    sources: dict[int, list[int]] = {n: [] for n in genome.nodes}
    for c in genome.connections.values():
        if c.enabled and c.innovation not in back:
            sources[c.out_node].append(c.in_node)
    level: dict[int, int] = {}
    for n in order:
        if genome.nodes[n].type in (NodeType.INPUT, NodeType.BIAS):
            level[n] = 0
        else:
            level[n] = 1 + max((level[s] for s in sources[n]), default=0)
    return level


class NumpyBackend:
    """All agents' networks in flat tables grouped by (depth level, activation), numpy-stepped."""

    name = "numpy"

    def __init__(
        self, num_agents: int, num_inputs: int, num_outputs: int, dtype: np.dtype, recurrent: bool
    ) -> None:
        self.dtype = dtype
        self.recurrent = recurrent
        self.num_agents, self.num_inputs, self.num_outputs = num_agents, num_inputs, num_outputs
        n, k, m = num_agents, num_inputs, num_outputs
        # Layout: [ZERO, SINK | inputs N·k | bias N | outputs N·m | hidden ...]; fixed regions make
        # writing the inputs and reading the outputs one contiguous copy each.
        self._input_start = RESERVED
        self._output_start = RESERVED + n * (k + 1)
        self._hidden_start = self._output_start + n * m
        size = self._hidden_start + max(16, 8 * n)
        self._values = np.zeros(size, dtype=self.dtype)
        self._previous = np.zeros(size, dtype=self.dtype)
        for buffer in (self._values, self._previous):
            buffer[RESERVED + n * k : self._output_start] = 1.0
        self._free_hidden: list[int] = list(range(size - 1, self._hidden_start - 1, -1))
        self._groups: dict[tuple[int, str], _Group] = {}
        self._schedule: list[_Group] = []
        self._brains = [_Brain() for _ in range(n)]

    def step(self, inputs: NDArray[np.floating]) -> NDArray[np.floating]:
        x = np.asarray(inputs)
        if self.recurrent:
            # The buffer holding the last step becomes `previous`; every cell a live connection
            # reads this step is rewritten before it is read, so the old contents never leak.
            self._values, self._previous = self._previous, self._values
        values, previous = self._values, self._previous
        values[self._input_start : self._input_start + x.size] = x.reshape(-1)
        for group in self._schedule:
            self._evaluate_group(group, values, previous)
        n, m = self.num_agents, self.num_outputs
        return values[self._output_start : self._output_start + n * m].reshape(n, m).copy()

    def _evaluate_group(
        self, group: _Group, values: NDArray[np.floating], previous: NDArray[np.floating]
    ) -> None:
        nodes, forward = group.nodes.columns, group.forward.columns
        if group.nodes.live <= 1:  # only the dummy row
            return
        size = group.nodes.capacity
        contribution = np.take(values, forward["source"])
        contribution *= forward["weight"]
        # numpy's stubs type every bincount as intp; with weights it is float.
        total: np.ndarray = np.bincount(forward["target"], contribution, minlength=size)
        if self.recurrent and group.back.live:
            back = group.back.columns
            delayed = np.take(previous, back["source"])
            delayed *= back["weight"]
            total += np.bincount(back["target"], delayed, minlength=size)
        if group.scaled:  # skipping `1.0 · x` changes no bit
            total *= nodes["response"]
        y = group.function(total)
        if self.recurrent:  # state fed back through identity or relu nodes stays finite
            np.clip(y, -RECURRENT_BOUND, RECURRENT_BOUND, out=y)
        values[nodes["cell"]] = y

    def set_row(self, slot: int, store: GenomeStore, row: int) -> None:
        self.set_genome(
            slot, get_genome(store, row, "recurrent" if self.recurrent else "feedforward")
        )

    def set_genome(self, slot: int, genome: Genome) -> None:
        self.clear(slot)
        order, back = node_order(genome)
        level = node_levels(genome, order, back)
        brain = self._brains[slot]
        cell = self._assign_cells(slot, genome, brain)
        by_group: dict[tuple[int, str], list[int]] = {}
        for n in order:
            node = genome.nodes[n]
            if level[n] > 0:
                by_group.setdefault((level[n], node.activation), []).append(n)
        incoming: dict[int, list[tuple[int, float, bool]]] = {}
        for c in genome.connections.values():
            if c.enabled:
                is_back = c.innovation in back
                incoming.setdefault(c.out_node, []).append((cell[c.in_node], c.weight, is_back))
        for key, members in by_group.items():
            group = self._group(*key)
            brain.rows.append(self._write_group(group, genome, members, cell, incoming))
        self._zero_state(brain, slot)

    def _assign_cells(self, slot: int, genome: Genome, brain: _Brain) -> dict[int, int]:
        """Value cell of each node: fixed for inputs, bias, outputs; free-stack cells for hidden."""
        k, m = self.num_inputs, self.num_outputs
        cell = {n: self._input_start + slot * k + i for i, n in enumerate(genome.input_ids)}
        bias = next(n.id for n in genome.nodes.values() if n.type == NodeType.BIAS)
        cell[bias] = self._input_start + self.num_agents * k + slot
        for j, n in enumerate(genome.output_ids):
            cell[n] = self._output_start + slot * m + j
        hidden = genome.hidden_ids
        brain.hidden = self._allocate_hidden(len(hidden))
        cell.update(zip(hidden, brain.hidden, strict=True))
        return cell

    def _allocate_hidden(self, count: int) -> list[int]:
        if count > len(self._free_hidden):
            old = len(self._values)
            extra = max(old, count)
            grown = [
                np.concatenate([b, np.zeros(extra, b.dtype)])
                for b in (self._values, self._previous)
            ]
            self._values, self._previous = grown
            self._free_hidden[:0] = range(old + extra - 1, old - 1, -1)
        cells = self._free_hidden[len(self._free_hidden) - count :]
        del self._free_hidden[len(self._free_hidden) - count :]
        return cells

    def _write_group(
        self,
        group: _Group,
        genome: Genome,
        members: list[int],
        cell: dict[int, int],
        incoming: dict[int, list[tuple[int, float, bool]]],
    ) -> tuple[_Group, list[int], list[int], list[int]]:
        node_rows = group.nodes.allocate(len(members))
        forward: list[tuple[int, int, int, float]] = []
        back: list[tuple[int, int, int, float]] = []
        for n, row in zip(members, node_rows, strict=True):
            fwd_rank = back_rank = 0
            for source, weight, is_back in incoming.get(n, ()):
                if is_back:
                    back.append((back_rank, row, source, weight))
                    back_rank += 1
                else:
                    forward.append((fwd_rank, row, source, weight))
                    fwd_rank += 1
        # Rank-major order: each node's sum still runs in its incoming order, but neighbouring
        # rows feed different nodes, so bincount's `+=` never waits on the previous row's store.
        forward.sort()
        back.sort()
        nodes = group.nodes.columns
        nodes["cell"][node_rows] = [cell[n] for n in members]
        responses = [genome.nodes[n].response for n in members]
        nodes["response"][node_rows] = responses
        group.scaled = group.scaled or any(r != 1.0 for r in responses)
        return (
            group,
            node_rows,
            _write_edges(group.forward, forward),
            _write_edges(group.back, back),
        )

    def _group(self, level: int, activation: str) -> _Group:
        group = self._groups.get((level, activation))
        if group is None:
            group = self._new_group(level, activation)
            self._groups[(level, activation)] = group
            self._schedule = [self._groups[key] for key in sorted(self._groups)]
        return group

    def _new_group(self, level: int, activation: str) -> _Group:
        capacity = max(4, self.num_agents)
        edge_columns: dict[str, tuple[DTypeLike, float]] = {
            "source": (np.intp, ZERO),
            "target": (np.intp, 0),
            "weight": (self.dtype, 0.0),
        }
        nodes = _Table({"cell": (np.intp, SINK), "response": (self.dtype, 0.0)}, capacity)
        nodes.allocate(1)  # the dummy row 0
        return _Group(
            level,
            activation,
            FAST_ACTIVATIONS.get(activation, ACTIVATION_FUNCTIONS[activation]),
            nodes,
            _Table(edge_columns, capacity),
            _Table(edge_columns, capacity if self.recurrent else 1),
        )

    def clear(self, slot: int) -> None:
        """Empty `slot`: free its rows and cells; it outputs zeros until the next `set_genome`."""
        brain = self._brains[slot]
        for group, node_rows, forward_rows, back_rows in brain.rows:
            group.nodes.release(node_rows)
            group.forward.release(forward_rows)
            group.back.release(back_rows)
        self._free_hidden.extend(reversed(brain.hidden))
        self._zero_state(brain, slot)
        self._brains[slot] = _Brain()

    def reset(self, slot: int) -> None:
        """Zero one agent's recurrent state (a new episode for that agent only)."""
        self._zero_state(self._brains[slot], slot)

    def reset_all(self) -> None:
        """Zero every agent's recurrent state."""
        for buffer in (self._values, self._previous):
            buffer[self._output_start :] = 0.0
            buffer[self._input_start : self._input_start + self.num_agents * self.num_inputs] = 0.0

    def _zero_state(self, brain: _Brain, slot: int) -> None:
        m = self.num_outputs
        start = self._output_start + slot * m
        for buffer in (self._values, self._previous):
            buffer[start : start + m] = 0.0
            buffer[brain.hidden] = 0.0

    def _slot_cells(self, slot: int) -> list[int]:
        """The slot's value cells: inputs, bias, outputs, then its hidden nodes' cells."""
        k, m = self.num_inputs, self.num_outputs
        inputs = range(self._input_start + slot * k, self._input_start + (slot + 1) * k)
        outputs = range(self._output_start + slot * m, self._output_start + (slot + 1) * m)
        bias = self._input_start + self.num_agents * k + slot
        return [*inputs, bias, *outputs, *self._brains[slot].hidden]

    def slot_state(self, slot: int) -> NDArray[np.floating]:
        cells = self._slot_cells(slot)
        return np.stack([self._values[cells], self._previous[cells]])

    def set_slot_state(self, slot: int, state: NDArray[np.floating]) -> None:
        cells = self._slot_cells(slot)
        self._values[cells] = state[0]
        self._previous[cells] = state[1]

    @property
    def num_connections(self) -> int:
        """Enabled connections of all agents together (the work of one `activate`)."""
        return sum(g.forward.live + (g.back.live if self.recurrent else 0) for g in self._schedule)


def _write_edges(table: _Table, edges: list[tuple[int, int, int, float]]) -> list[int]:
    """Write `(rank, target row, source cell, weight)` edges into free rows, in list order."""
    rows = table.allocate(len(edges))
    if rows:
        _, targets, sources, weights = zip(*edges, strict=True)
        table.columns["source"][rows] = sources
        table.columns["weight"][rows] = weights
        table.columns["target"][rows] = targets
    return rows
