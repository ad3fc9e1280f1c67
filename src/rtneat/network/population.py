"""Whole-population batched evaluation: every agent's network evaluated in one call (SPEC §8).

`PopulationNetwork.activate(inputs[N, k])` steps every agent's network once, by one
`population_step` call over every agent's program packed in flat arrays (`network.population_step`:
compiled, or the same source as plain Python under RTNEAT_NO_JIT). The semantics are SPEC §1's:
inputs and bias (1.0) take their values, every other node is `act(response · Σ w·value(src))`
over its enabled incoming connections; in recurrent mode back edges (`network.layout`) read the
previous step's values, and every node's value is kept within ±`activations.RECURRENT_BOUND`.

A brain swap (rtNEAT step 6, thesis §2.9) writes one genome's program into one slot, from a
`Genome` (`set_genome`) or straight from a `GenomeStore` row (`set_row`), in O(size of one
genome), independent of N: a few slice writes into the slot's ranges, relocating the slot to the
end only when the new program outgrows the slot's spare capacity. The kernel evaluates each
block of `CHUNK` agents from the block's plan (`plan_block`: its nodes grouped by level and
fan-in), which is O(block) to rewrite, so a swap does not rewrite it: the kernel walks the slot's
program instead, until an eighth of the block's slots are walked (`WALKED_SHARE`) and the block
is re-planned.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import DTypeLike, NDArray

from rtneat.genome.genome import MODES, Genome, Mode
from rtneat.genome.store import GenomeStore, new_store, put_genome
from rtneat.jit import Compiled
from rtneat.network.population_step import (
    CHUNK,
    MAX_CELLS,
    Plans,
    Programs,
    Scratch,
    population_step,
    row_program,
)

RECORD_COLUMNS = ("cell", "forward", "back", "level", "activation", "response")  # `Programs`'
MAX_VALUE_CELLS = 2**32  # cells of all agents together: the kernel's plans index them as uint32
WALKED_SHARE = 8  # a block is re-planned once 1/8 of its slots are walked
# Typed once: through the dispatcher each swap re-derived the store's type (~80 µs a swap).
_row_program = Compiled(row_program)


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


class PopulationNetwork:
    """All agents' networks in flat arrays, evaluated one input row per agent in one call.

    Slots `0..N-1` each hold one agent's brain; `set_genome(slot, genome)` or
    `set_row(slot, store, row)` swaps it in O(genome). An empty slot outputs zeros. `dtype` is
    float64 (default) or float32 (for the game): plain arithmetic in that width, float32
    sigmoids by `activations.sigmoid32` (≤1e-7 from the exact sigmoid), float64 ones by libm
    `exp`; the same bits compiled or not.
    """

    def __init__(
        self,
        num_agents: int,
        num_inputs: int,
        num_outputs: int,
        *,
        mode: Mode = "feedforward",
        dtype: DTypeLike = np.float64,
    ) -> None:
        if mode not in MODES:
            raise ValueError(f"mode {mode!r} is not one of {', '.join(MODES)}")
        self.dtype = np.dtype(dtype)
        if self.dtype not in (np.dtype(np.float64), np.dtype(np.float32)):
            raise ValueError(f"dtype {self.dtype} is not float64 or float32")
        self.num_agents = num_agents
        self.num_inputs = num_inputs
        self.num_outputs = num_outputs
        self.mode: Mode = mode
        n = num_agents
        dtype = self.dtype
        self.fixed = num_inputs + 1 + num_outputs
        self.records = _Region(
            n,
            {
                "cell": np.uint16,
                "forward": np.uint16,
                "back": np.uint16,
                "level": np.uint16,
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
        blocks = -(-n // CHUNK)
        self.stale = np.ones(blocks, dtype=np.bool_)  # blocks whose plan must be rewritten
        self.walked = np.zeros(n, dtype=np.bool_)  # slots swapped since their block's plan
        self.walkers = np.zeros(blocks, dtype=np.int64)  # walked slots of each block
        # The walk's cursor per walked slot: record, connection, end, value base.
        self.cursor = [np.zeros(min(n, CHUNK), dtype=np.int64) for _ in range(4)]
        self.block_node_start, self.block_node_room, self.block_edge_start = (
            np.zeros(blocks, dtype=np.int64) for _ in range(3)
        )
        self.block_edge_room, self.block_levels = (
            np.zeros(blocks, dtype=np.int64) for _ in range(2)
        )
        self._programs: Programs | None = None  # made of the arrays in `_programs_of`
        self._programs_of: tuple[Any, ...] = ()
        self._lay_out_plan()

    @classmethod
    def from_genomes(
        cls, genomes: Sequence[Genome], *, dtype: DTypeLike = np.float64
    ) -> PopulationNetwork:
        """A population with `genomes[i]` in slot i; the first genome fixes the shape and mode."""
        if not genomes:
            raise ValueError("from_genomes needs at least one genome")
        first = genomes[0]
        population = cls(
            len(genomes), len(first.input_ids), len(first.output_ids), mode=first.mode, dtype=dtype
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
        return self._step(x)

    def set_genome(self, slot: int, genome: Genome) -> None:
        """Brain swap: put `genome`'s network into `slot`, in O(size of the genome).

        The slot's recurrent state starts at zero, as a newborn's does.
        """
        shape = (len(genome.input_ids), len(genome.output_ids))
        if shape != (self.num_inputs, self.num_outputs) or genome.mode != self.mode:
            raise ValueError(
                f"genome has {shape[0]} inputs, {shape[1]} outputs, mode {genome.mode!r}; this "
                f"population needs {self.num_inputs}, {self.num_outputs}, {self.mode!r}"
            )
        genes, nodes = max(1, len(genome.connections)), max(1, len(genome.nodes))
        self.set_row(slot, put_genome(new_store(1, genes, nodes), 0, genome), 0)

    def set_row(self, slot: int, store: GenomeStore, row: int) -> None:
        """Brain swap from a genome store: `slot` gets the network of the genome in `row`
        (read in this population's mode), evaluated bit for bit as `set_genome` of
        `get_genome(store, row, mode)` would, without building the `Genome`. The caller keeps
        the row's shape right (the core's rows all share the task's inputs and outputs)."""
        self._set_program(slot, _row_program(store, row, self.recurrent))

    def clear(self, slot: int) -> None:
        """Empty `slot`: it outputs zeros until the next swap."""
        self._walk(slot)
        self.count[slot] = 0
        self.edges[slot] = 0
        self.reset(slot)

    def reset(self, slot: int) -> None:
        """Zero one agent's recurrent state (a new episode for that agent only)."""
        start = int(self.cells.start[slot])
        end = start + int(self.cells.capacity[slot])
        self.values[start:end] = 0.0
        self.previous[start:end] = 0.0

    def reset_all(self) -> None:
        """Zero every agent's recurrent state."""
        self.values[:] = 0.0
        self.previous[:] = 0.0

    def slot_state(self, slot: int) -> NDArray[np.floating]:
        """What one agent's next recurrent step depends on beside its inputs: a `(2, cells)`
        copy of its value cells after the last step and the step before (inputs, bias, then
        its evaluated nodes in `population_step.agent_program`'s order): a state is put back
        into a slot holding the same genome."""
        cells = self._slot_cells(slot)
        return np.stack([self.values[cells], self.previous[cells]])

    def set_slot_state(self, slot: int, state: NDArray[np.floating]) -> None:
        """Put back a `slot_state` (of the same genome): the agent then steps bit for bit as
        the one it was taken from. ValueError if its shape does not fit."""
        cells = self._slot_cells(slot)
        values = np.asarray(state, dtype=self.dtype)
        expected = (2, cells.stop - cells.start)
        if values.shape != expected:
            raise ValueError(
                f"slot {slot}: a recurrent state of shape {values.shape}, its network has {expected}"
            )
        self.values[cells] = values[0]
        self.previous[cells] = values[1]

    @property
    def num_connections(self) -> int:
        """Enabled connections of all agents together (the work of one `activate`)."""
        return int(self.edges.sum())

    # -- the packed programs ------------------------------------------------------------

    def _lay_out_plan(self) -> None:
        """Give every block plan regions for its nodes and edges with spare room, all stale.

        Run when a block outgrows its room: the spare quarter makes that rare.
        """
        nodes, edges = self._block_totals()
        self.block_node_room[:] = nodes + nodes // 4 + 16  # > nodes: `back_start` has a row more
        self.block_edge_room[:] = edges + edges // 4 + 64
        self.block_node_start[1:] = np.cumsum(self.block_node_room[:-1])
        self.block_edge_start[1:] = np.cumsum(self.block_edge_room[:-1])
        node_rows = int(self.block_node_room.sum())
        edge_rows = int(self.block_edge_room.sum())
        ranges = {  # per level row and per bucket row: the plan's ranges and fields
            name: np.zeros(node_rows, dtype=np.int64)
            for name in Plans._fields
            if name.startswith(("level_", "bucket_"))
        }
        self.plans = Plans(
            stale=self.stale,
            walked=self.walked,
            block_node_start=self.block_node_start,
            block_node_room=self.block_node_room,
            block_edge_start=self.block_edge_start,
            block_edge_room=self.block_edge_room,
            block_levels=self.block_levels,
            **ranges,
            node_cell=np.zeros(node_rows, dtype=np.uint32),
            node_response=np.zeros(node_rows, dtype=self.dtype),
            node_activation=np.zeros(node_rows, dtype=np.int8),
            others=np.zeros(node_rows, dtype=np.uint32),
            back_start=np.zeros(node_rows, dtype=np.int64),
            edge_cell=np.zeros(edge_rows, dtype=np.uint32),
            edge_weight=np.zeros(edge_rows, dtype=self.dtype),
        )
        self._level_scratch()
        self._replan(slice(None))

    def _level_scratch(self) -> None:
        """The kernel's buffers: a level holds at most a block's plan, or all walked records."""
        widest = int(self.block_node_room.max(initial=1))
        size = max(widest, len(self.records.columns["cell"]))
        record, connection, end, base = self.cursor
        self.scratch = Scratch(
            sums=np.zeros(size, dtype=self.dtype),
            sigmoids=np.zeros(size, dtype=self.dtype),
            delayed=np.zeros(size, dtype=self.dtype),
            scale=np.zeros(size, dtype=np.float32),
            target_cell=np.zeros(size, dtype=np.int64),
            target_sum=np.zeros(size, dtype=np.int64),
            target_record=np.zeros(size, dtype=np.int64),
            cursor_record=record,
            cursor_connection=connection,
            cursor_end=end,
            cursor_base=base,
        )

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

    def _packed_programs(self) -> Programs:
        """`Programs` of the current arrays, made again only after a region grew or compacted
        (a struct costs µs to make: the arrays' types are read)."""
        rec, connections = self.records.columns, self.connections.columns
        arrays = (
            self.cells.start,
            self.records.start,
            self.count,
            self.connections.start,
            *(rec[name] for name in RECORD_COLUMNS),
            connections["source"],
            connections["weight"],
        )
        if self._programs is None or any(
            a is not b for a, b in zip(arrays, self._programs_of, strict=True)
        ):
            self._programs = Programs(*arrays)
            self._programs_of = arrays
        return self._programs

    def _slot_cells(self, slot: int) -> slice:
        """The slot's program cells: inputs, bias, then its evaluated nodes."""
        start = int(self.cells.start[slot])
        return slice(start, start + self.num_inputs + 1 + int(self.count[slot]))

    def _set_program(self, slot: int, program: Any) -> None:
        *columns, source, weight, cells = program
        if cells < 0:  # validate_genome rules this out for feed-forward genomes
            raise ValueError("cannot order a cyclic feed-forward genome")
        if cells > MAX_CELLS:  # fan-in and level are below the node count too
            raise ValueError(
                f"a genome of {cells:,} nodes is beyond the packed layout's {MAX_CELLS:,}"
            )
        count, edges = len(columns[0]), len(source)
        self._walk(slot)
        r = self.records.reserve(slot, count)
        c = self.connections.reserve(slot, edges)
        base = self._cells(slot, cells)
        rec = self.records.columns
        for name, column in zip(RECORD_COLUMNS, columns, strict=True):
            rec[name][r : r + count] = column
        self.connections.columns["source"][c : c + edges] = source
        self.connections.columns["weight"][c : c + edges] = weight
        self.count[slot] = count
        self.edges[slot] = edges
        if not self.scaled:  # (a Python loop: cheaper than numpy's calls on ~10 numbers)
            self.scaled = any(x != 1.0 for x in columns[-1].tolist())  # responses
        self.reset(slot)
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

    def _fit_plan(self) -> None:
        """Re-lay the plan regions if a stale block's nodes or edges outgrew its room."""
        nodes, edges = self._block_totals()
        outgrown = (nodes >= self.block_node_room) | (edges > self.block_edge_room)
        if (outgrown & self.stale).any():
            self._lay_out_plan()
        self.replanning = False

    def _step(self, inputs: NDArray[np.floating]) -> NDArray[np.floating]:
        inputs = np.ascontiguousarray(inputs, dtype=self.dtype)
        recurrent = self.recurrent
        if recurrent:
            self.values, self.previous = self.previous, self.values
        outputs = np.empty((inputs.shape[0], self.num_outputs), dtype=self.dtype)
        if self.replanning:
            self._fit_plan()
        if len(self.scratch.sums) < len(self.records.columns["cell"]):  # (`_lay_out_plan`
            self._level_scratch()  # fits the plans)
        population_step(
            inputs,
            outputs,
            self.values,
            self.previous,
            recurrent,
            self.scaled,
            self._packed_programs(),
            self.plans,
            self.scratch,
        )
        return outputs
