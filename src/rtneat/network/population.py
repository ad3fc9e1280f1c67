"""Whole-population batched evaluation: every agent's network in flat arrays (SPEC §8, DESIGN).

All N agents' networks live in one value buffer and a few flat tables, grouped by
`(depth level, activation)`. One call to `PopulationNetwork.activate(inputs[N, k])` evaluates
every agent's network one step, level by level across the whole population: per group, one gather
of source values, one multiply by the weights and one `np.bincount` sums the weighted inputs of
every node of that level, then one activation call. The semantics are `compile_genome`'s
(SPEC §1): inputs and bias (1.0) take their values, every other node is
`act(response · Σ w·value(src))` over its enabled incoming connections; in recurrent mode back
edges (as `node_order` classifies them) read the previous step's values.

A brain swap (rtNEAT step 6, thesis §2.9) frees the old genome's table rows and writes the new
genome's rows into free ones: O(size of one genome), independent of N. Tables grow by doubling
when they run out of free rows, so growth is amortised.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import DTypeLike, NDArray

from rtneat.genome.genes import NodeType
from rtneat.genome.genome import MODES, Genome, Mode
from rtneat.genome.store import ACTIVATION_CODES
from rtneat.jit import warm_up
from rtneat.network.activations import ACTIVATION_FUNCTIONS
from rtneat.network.kernels import (
    CHUNK,
    EDGE_ROOM,
    EDGE_START,
    NODE_ROOM,
    NODE_START,
    population_step,
)
from rtneat.network.phenotype import node_order

Index = NDArray[np.intp]

# One node record of the packed layout (`kernels.NODE`, `FORWARD`, `BACK`, `LEVEL`).
RECORD = np.dtype(
    [("node", np.uint16), ("forward", np.uint16), ("back", np.uint16), ("level", np.uint16)]
)
MAX_CELLS = 2**16 - 1  # local cells (and so fan-in and level) an agent's program may have
MAX_VALUE_CELLS = 2**32  # cells of all agents together: the kernel's plans index them as uint32
WALKED_SHARE = 8  # `PackedPopulation` re-plans a block once 1/8 of its slots are walked

# Reserved cells of the value buffer: ZERO always holds 0.0 and is what free connection rows read;
# SINK takes the writes of free node rows and is never read by a live connection.
ZERO = 0
SINK = 1
BACKENDS = ("auto", "numba", "numpy")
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


class PopulationNetwork:
    """All agents' phenotypes in flat arrays, evaluated one input row per agent in one call.

    Slots `0..N-1` each hold one agent's brain; `set_genome(slot, genome)` swaps it in O(genome).
    An empty slot outputs zeros. `dtype` is float64 (default) or float32 (for the game).

    `backend`: "numba" steps a per-agent packed layout with one compiled kernel, level by level
    across all agents (`PackedPopulation`), "numpy" the grouped layout below; "auto" (the
    default) takes numba whenever it is installed. The choice is fixed per population, so a run
    is deterministic. In float64 the two agree to rounding (≤1e-12: same sums, libm vs numpy
    `exp`). In float32 the numba kernel is plain float32 arithmetic with `kernels.sigmoid32`
    (≤1e-7 from the exact sigmoid; the same bits on every machine for sigmoid, identity and relu
    nodes), while the numpy backend sums float32 products in float64: they agree to ~1e-6.
    """

    def __init__(
        self,
        num_agents: int,
        num_inputs: int,
        num_outputs: int,
        *,
        mode: Mode = "feedforward",
        dtype: DTypeLike = np.float64,
        backend: str = "auto",
    ) -> None:
        if backend not in BACKENDS:
            raise ValueError(f"backend {backend!r} is not one of {', '.join(BACKENDS)}")
        if mode not in MODES:
            raise ValueError(f"mode {mode!r} is not one of {', '.join(MODES)}")
        self.dtype = np.dtype(dtype)
        if self.dtype not in (np.dtype(np.float64), np.dtype(np.float32)):
            raise ValueError(f"dtype {self.dtype} is not float64 or float32")
        self.num_agents = num_agents
        self.num_inputs = num_inputs
        self.num_outputs = num_outputs
        self.mode: Mode = mode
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
        use_numba = backend == "numba" or (backend == "auto" and warm_up())
        if use_numba and not warm_up():
            raise ValueError("backend 'numba' needs numba (unset RTNEAT_NO_NUMBA)")
        self._packed = PackedPopulation(n, k, m, self.dtype) if use_numba else None

    @property
    def backend(self) -> str:
        return "numpy" if self._packed is None else "numba"

    @classmethod
    def from_genomes(
        cls, genomes: Sequence[Genome], *, dtype: DTypeLike = np.float64, backend: str = "auto"
    ) -> PopulationNetwork:
        """A population with `genomes[i]` in slot i; the first genome fixes the shape and mode."""
        if not genomes:
            raise ValueError("from_genomes needs at least one genome")
        first = genomes[0]
        population = cls(
            len(genomes),
            len(first.input_ids),
            len(first.output_ids),
            mode=first.mode,
            dtype=dtype,
            backend=backend,
        )
        for slot, genome in enumerate(genomes):
            population.set_genome(slot, genome)
        return population

    @property
    def recurrent(self) -> bool:
        return self.mode == "recurrent"

    def activate(self, inputs: NDArray[np.floating]) -> NDArray[np.floating]:
        """One step for every agent: `inputs[N, k]` (row i for slot i) → `outputs[N, m]`.

        Recurrent mode advances each agent's persistent state; back edges read the previous step.
        """
        x = np.asarray(inputs)
        if x.shape != (self.num_agents, self.num_inputs):
            raise ValueError(
                f"expected inputs of shape ({self.num_agents}, {self.num_inputs}), got {x.shape}"
            )
        if self._packed is not None:
            if population_step.compiled is None:
                warm_up(wait=True)  # compiled off-thread since construction; cached on disk
            return self._packed.step(np.ascontiguousarray(x, dtype=self.dtype), self.recurrent)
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
        values[nodes["cell"]] = group.function(total)

    def set_genome(self, slot: int, genome: Genome) -> None:
        """Brain swap: put `genome`'s network into `slot`, in O(size of the genome).

        The slot's recurrent state starts at zero, as a newborn's does.
        """
        self._check_genome(genome)
        if self._packed is not None:
            self._packed.set_program(slot, agent_program(genome))
            return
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

    def _check_genome(self, genome: Genome) -> None:
        shape = (len(genome.input_ids), len(genome.output_ids))
        if shape != (self.num_inputs, self.num_outputs) or genome.mode != self.mode:
            raise ValueError(
                f"genome has {shape[0]} inputs, {shape[1]} outputs, mode {genome.mode!r}; this "
                f"population needs {self.num_inputs}, {self.num_outputs}, {self.mode!r}"
            )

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
        edge_columns = {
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
        if self._packed is not None:
            self._packed.clear(slot)
            return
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
        if self._packed is not None:
            self._packed.zero(slot)
            return
        self._zero_state(self._brains[slot], slot)

    def reset_all(self) -> None:
        """Zero every agent's recurrent state."""
        if self._packed is not None:
            self._packed.values[:] = 0.0
            self._packed.previous[:] = 0.0
            return
        for buffer in (self._values, self._previous):
            buffer[self._output_start :] = 0.0
            buffer[self._input_start : self._input_start + self.num_agents * self.num_inputs] = 0.0

    def _zero_state(self, brain: _Brain, slot: int) -> None:
        m = self.num_outputs
        start = self._output_start + slot * m
        for buffer in (self._values, self._previous):
            buffer[start : start + m] = 0.0
            buffer[brain.hidden] = 0.0

    @property
    def num_connections(self) -> int:
        """Enabled connections of all agents together (the work of one `activate`)."""
        if self._packed is not None:
            return int(self._packed.edges.sum())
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


Program = tuple[
    NDArray[np.uint16],  # [count, 4] per evaluated node: local cell, forward, back edges, level
    NDArray[np.int8],  # record_activation code
    NDArray[np.float64],  # record_response
    NDArray[np.uint16],  # source: local index read by each connection
    NDArray[np.float64],  # weight
    int,  # number of local node cells
]


def agent_program(genome: Genome) -> Program:
    """One agent's network in evaluation order, for `kernels.population_step`.

    Evaluation order: by depth level, then topological order (a level's nodes never feed each
    other, so any order within a level computes the same numbers). Local cells: inputs, bias,
    outputs (genome order), then hidden nodes in topological order. A node's connections keep the
    genes' order (enabled ones; back edges after forward ones), so each sum adds in the order the
    grouped numpy evaluator adds in.
    """
    order, back = node_order(genome)
    nodes = genome.nodes
    local = {n: i for i, n in enumerate(genome.input_ids)}
    local.update((n.id, len(local)) for n in nodes.values() if n.type == NodeType.BIAS)
    local.update((n, len(local)) for n in genome.output_ids)
    sources_types = (NodeType.INPUT, NodeType.BIAS)
    topological = [n for n in order if nodes[n].type not in sources_types]
    for n in topological:
        if n not in local:
            local[n] = len(local)
    forward: dict[int, list[tuple[int, float]]] = {n: [] for n in topological}
    delayed: dict[int, list[tuple[int, float]]] = {n: [] for n in topological}
    for c in genome.connections.values():
        if c.enabled:
            target = delayed if c.innovation in back else forward
            target[c.out_node].append((local[c.in_node], c.weight))
    depth = [0] * len(local)  # `node_levels` by local cell, from the lists just built
    for n in topological:
        deepest = 0
        for s, _ in forward[n]:
            if depth[s] > deepest:
                deepest = depth[s]
        depth[local[n]] = deepest + 1
    evaluated = sorted(topological, key=lambda n: depth[local[n]])
    edges: list[tuple[int, float]] = []
    for n in evaluated:
        edges += forward[n]
        edges += delayed[n]
    if len(local) > MAX_CELLS:  # fan-in and level are below the node count too
        raise ValueError(
            f"a genome of {len(local):,} nodes is beyond the packed layout's {MAX_CELLS:,}"
        )
    return (
        np.array(
            [(local[n], len(forward[n]), len(delayed[n]), depth[local[n]]) for n in evaluated],
            dtype=np.uint16,
        ).reshape(-1, 4),
        np.array([ACTIVATION_CODES[nodes[n].activation] for n in evaluated], dtype=np.int8),
        np.array([nodes[n].response for n in evaluated], dtype=np.float64),
        np.array([s for s, _ in edges], dtype=np.uint16),
        np.array([w for _, w in edges], dtype=np.float64),
        len(local),
    )


class _Region:
    """A growable array with per-slot contiguous ranges that carry spare capacity."""

    slack = 256  # abandoned cells tolerated beyond the live count before compacting

    def __init__(self, slots: int, columns: dict[str, DTypeLike], capacity: int) -> None:
        self.columns = {name: np.zeros(max(capacity, 1), dtype=d) for name, d in columns.items()}
        self.start = np.zeros(slots, dtype=np.int64)
        self.capacity = np.zeros(slots, dtype=np.int64)
        self.used = 0  # cells handed out (live or abandoned by a relocation)
        self.live = 0  # cells of current ranges

    def reserve(self, slot: int, need: int) -> int:
        """Start of a range of at least `need` cells for `slot`: in place if it fits."""
        if need <= self.capacity[slot]:
            return int(self.start[slot])
        capacity = need + need // 2 + 2  # spare room: a slightly bigger child swaps in place
        size = len(next(iter(self.columns.values()))) if self.columns else self.used + capacity
        if self.used + capacity > size:
            grown = max(2 * size, self.used + capacity)
            for name, column in self.columns.items():
                wide = np.zeros(grown, dtype=column.dtype)
                wide[: self.used] = column[: self.used]
                self.columns[name] = wide
        self.live += capacity - int(self.capacity[slot])
        self.start[slot] = self.used
        self.capacity[slot] = capacity
        self.used += capacity
        return int(self.start[slot])

    @property
    def fragmented(self) -> bool:
        """Whether ranges abandoned by relocations hold more cells than the live ones."""
        return self.used > 2 * self.live + self.slack

    def compact(self) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Close the holes: ranges laid out again in slot order. Returns (gather index, shift).

        `gather[i]` is the old cell now at cell i; `shift[slot]` how far each slot's range moved.
        """
        new_start = np.zeros_like(self.start)
        np.cumsum(self.capacity[:-1], out=new_start[1:])
        total = int(self.capacity.sum())
        shift = new_start - self.start
        gather = np.arange(total, dtype=np.int64) - np.repeat(shift, self.capacity)
        for name, column in self.columns.items():
            moved = np.zeros(max(total, 1), dtype=column.dtype)
            moved[:total] = column[gather]
            self.columns[name] = moved
        self.start = new_start
        self.used = self.live = total
        return gather, shift


class PackedPopulation:
    """Every agent's program contiguous in flat arrays, stepped by one compiled kernel call.

    A swap writes one program into its slot's ranges (a few slice writes), relocating the slot to
    the end only when the new program outgrows the slot's spare capacity. The kernel evaluates
    each block of `kernels.CHUNK` agents from the block's plan (`kernels.plan_block`: its nodes
    grouped by level and fan-in), which is O(block) to rewrite, so a swap does not rewrite it:
    the kernel walks the slot's program instead, until an eighth of the block's slots are walked
    (`WALKED_SHARE`) and the block is re-planned.
    """

    def __init__(self, num_agents: int, num_inputs: int, num_outputs: int, dtype: np.dtype) -> None:
        n = num_agents
        self.num_inputs, self.num_outputs, self.dtype = num_inputs, num_outputs, dtype
        self.fixed = num_inputs + 1 + num_outputs
        self.records = _Region(
            n,
            {
                "record": RECORD,
                "activation": np.int8,
                "response": dtype,
            },
            4 * n,
        )
        self.connections = _Region(n, {"source": np.uint16, "weight": dtype}, 16 * n)
        self.cells = _Region(n, {}, 0)
        self.compactions = 0
        self.scaled = False  # whether any program ever had a response other than 1
        self.count = np.zeros(n, dtype=np.int64)  # evaluated nodes of each slot
        self.edges = np.zeros(n, dtype=np.int64)  # connections of each slot
        self.values = np.zeros(max(1, n * (self.fixed + 4)), dtype=dtype)
        self.previous = np.zeros_like(self.values)
        for slot in range(n):
            self._cells(slot, self.fixed)
        empty = np.zeros(0, RECORD)
        self._record_view = (empty, empty.view(np.uint16).reshape(-1, 4))
        blocks = -(-n // CHUNK)
        self.stale = np.ones(blocks, dtype=np.bool_)  # blocks whose plan must be rewritten
        self.walked = np.zeros(n, dtype=np.bool_)  # slots swapped since their block's plan
        self.walkers = np.zeros(blocks, dtype=np.int64)  # walked slots of each block
        self.cursor = np.zeros((min(n, CHUNK), 4), dtype=np.int64)  # the kernel's walk state
        self.block_plan = np.zeros((blocks, 5), dtype=np.int64)
        self._lay_out_plan()

    def _lay_out_plan(self) -> None:
        """Give every block plan regions for its nodes and edges with spare room, all stale.

        Run when a block outgrows its room: the spare quarter makes that rare.
        """
        nodes, edges = self._block_totals()
        plan = self.block_plan
        plan[:, NODE_ROOM] = nodes + nodes // 4 + 16  # > nodes: `back_start` has one row more
        plan[:, EDGE_ROOM] = edges + edges // 4 + 64
        for start, room in ((NODE_START, NODE_ROOM), (EDGE_START, EDGE_ROOM)):
            plan[1:, start] = np.cumsum(plan[:-1, room])
        node_rows = int(plan[:, NODE_ROOM].sum())
        edge_rows = int(plan[:, EDGE_ROOM].sum())
        self.level_plan = np.zeros((node_rows, 6), dtype=np.int64)
        self.bucket_plan = np.zeros((node_rows, 4), dtype=np.int64)
        self.node_cell = np.zeros(node_rows, dtype=np.uint32)
        self.node_response = np.zeros(node_rows, dtype=self.dtype)
        self.node_activation = np.zeros(node_rows, dtype=np.int8)
        self.others = np.zeros(node_rows, dtype=np.uint32)
        self.back_start = np.zeros(node_rows, dtype=np.int64)
        self.edge_cell = np.zeros(edge_rows, dtype=np.uint32)
        self.edge_weight = np.zeros(edge_rows, dtype=self.dtype)
        self._level_scratch()
        self._replan(slice(None))

    def _level_scratch(self) -> None:
        """The kernel's buffers: a level holds at most a block's plan, or all walked records."""
        widest = int(self.block_plan[:, NODE_ROOM].max(initial=1))
        size = max(widest, len(self.records.columns["record"]))
        self.level_sums = np.zeros((3, size), dtype=self.dtype)  # z, y, back-edge sums
        self.level_target = np.zeros((3, size), dtype=np.int64)
        self.level_scale = np.zeros(size, dtype=np.float32)

    def _block_totals(self) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Nodes and edges of each block's programs."""
        starts = np.arange(0, len(self.count), CHUNK)
        return np.add.reduceat(self.count, starts), np.add.reduceat(self.edges, starts)

    def _replan(self, blocks: slice | int) -> None:
        """Have the kernel rewrite these blocks' plans (it clears their slots' `walked`)."""
        self.stale[blocks] = True
        self.walkers[blocks] = 0
        self.replanning = True

    def _walk(self, slot: int) -> None:
        """Before `slot` changes program: the kernel walks it from its program until the block is
        re-planned, once 1/`WALKED_SHARE` of its slots are walked (a walk costs about a planned
        agent's time again, a re-plan a few hundred of them). The plan's nodes of the old program
        still run, before the walk, so the walk's writes are the ones left in the slot's cells."""
        block = slot // CHUNK
        if self.stale[block] or self.walked[slot]:
            return
        self.walked[slot] = True
        self.walkers[block] += 1
        if self.walkers[block] * WALKED_SHARE >= min(CHUNK, len(self.walked)):
            self._replan(block)

    def _cells(self, slot: int, need: int) -> int:
        base = self.cells.reserve(slot, need)
        if self.cells.used > len(self.values):
            grown = max(2 * len(self.values), self.cells.used)
            if grown > MAX_VALUE_CELLS:
                raise ValueError(f"the packed layout holds at most {MAX_VALUE_CELLS:,} cells")
            for name in ("values", "previous"):
                wide = np.zeros(grown, dtype=self.dtype)
                old = getattr(self, name)
                wide[: len(old)] = old
                setattr(self, name, wide)
        return base

    def _record_rows(self) -> NDArray[np.uint16]:
        """The record column as `[rows, 4]` uint16 (kernels.NODE, ...), cached: a view per call
        costs a microsecond, and a structured-array write three times a plain one."""
        column = self.records.columns["record"]
        if self._record_view[0] is not column:  # the column grew or was compacted
            self._record_view = (column, column.view(np.uint16).reshape(-1, 4))
        return self._record_view[1]

    def set_program(self, slot: int, program: Program) -> None:
        record, activation, response, source, weight, cells = program
        count, edges = len(record), len(source)
        self._walk(slot)
        r = self.records.reserve(slot, count)
        c = self.connections.reserve(slot, edges)
        base = self._cells(slot, cells)
        rec = self.records.columns
        self._record_rows()[r : r + count] = record
        rec["activation"][r : r + count] = activation
        rec["response"][r : r + count] = response
        self.connections.columns["source"][c : c + edges] = source
        self.connections.columns["weight"][c : c + edges] = weight
        self.count[slot] = count
        self.edges[slot] = edges
        if not self.scaled:  # (a Python loop: cheaper than numpy's calls on ~10 numbers)
            self.scaled = any(x != 1.0 for x in response.tolist())
        self.zero(slot)
        del base
        if self.records.fragmented or self.connections.fragmented or self.cells.fragmented:
            self.compact()

    def compact(self) -> None:
        """Re-lay every region without holes; records' connection offsets follow their slot."""
        self.compactions += 1
        self.records.compact()
        self.connections.compact()
        gather, _ = self.cells.compact()
        for name in ("values", "previous"):
            setattr(self, name, getattr(self, name)[gather].copy())
        self._replan(slice(None))  # the plans hold absolute value cells

    def clear(self, slot: int) -> None:
        self._walk(slot)
        self.count[slot] = 0
        self.edges[slot] = 0
        self.zero(slot)

    def zero(self, slot: int) -> None:
        start = int(self.cells.start[slot])
        end = start + int(self.cells.capacity[slot])
        self.values[start:end] = 0.0
        self.previous[start:end] = 0.0

    def _fit_plan(self) -> None:
        """Re-lay the plan regions if a stale block's nodes or edges outgrew its room."""
        nodes, edges = self._block_totals()
        plan = self.block_plan
        outgrown = (nodes >= plan[:, NODE_ROOM]) | (edges > plan[:, EDGE_ROOM])
        if (outgrown & self.stale).any():
            self._lay_out_plan()
        self.replanning = False

    def step(self, inputs: NDArray[np.floating], recurrent: bool) -> NDArray[np.floating]:
        step = population_step.compiled
        assert step is not None
        if recurrent:
            self.values, self.previous = self.previous, self.values
        outputs = np.empty((inputs.shape[0], self.num_outputs), dtype=self.dtype)
        if self.replanning:
            self._fit_plan()
        rec = self.records.columns
        if self.level_sums.shape[1] < len(rec["record"]):  # (`_lay_out_plan` fits the plans)
            self._level_scratch()
        step(
            inputs,
            outputs,
            self.values,
            self.previous,
            recurrent,
            self.scaled,
            self.cells.start,
            self.records.start,
            self.count,
            self.connections.start,
            self._record_rows(),
            rec["activation"],
            rec["response"],
            self.connections.columns["source"],
            self.connections.columns["weight"],
            self.stale,
            self.walked,
            self.block_plan,
            self.level_plan,
            self.bucket_plan,
            self.node_cell,
            self.node_response,
            self.node_activation,
            self.others,
            self.back_start,
            self.edge_cell,
            self.edge_weight,
            self.cursor,
            self.level_sums,
            self.level_target,
            self.level_scale,
        )
        return outputs
