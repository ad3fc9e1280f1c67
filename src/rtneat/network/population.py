"""Whole-population batched evaluation: every agent's network evaluated in one call (SPEC §8).

`PopulationNetwork.activate(inputs[N, k])` steps every agent's network once. The semantics are
`compile_genome`'s (SPEC §1): inputs and bias (1.0) take their values, every other node is
`act(response · Σ w·value(src))` over its enabled incoming connections; in recurrent mode back
edges (as `node_order` classifies them) read the previous step's values, and every node's value
is kept within ±`kernels.RECURRENT_BOUND`.

A brain swap (rtNEAT step 6, thesis §2.9) writes one genome's network into one slot, from a
`Genome` (`set_genome`) or straight from a `GenomeStore` row (`set_row`), in O(size of one
genome), independent of N.

The work is done by a backend object chosen once, at construction: `NumbaBackend` (the packed
layout stepped by the compiled kernel, `network.numba_backend`) normally, `NumpyBackend`
(grouped tables stepped by numpy, `network.numpy_backend`) when `RTNEAT_NO_JIT=1` turns the
compiler off, where the kernel would run as plain Python loops.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np
from numpy.typing import DTypeLike, NDArray

from rtneat.genome.genome import MODES, Genome, Mode
from rtneat.genome.store import GenomeStore
from rtneat.jit import jit_enabled
from rtneat.network.numba_backend import NumbaBackend
from rtneat.network.numpy_backend import NumpyBackend

BACKENDS = ("auto", "numba", "numpy")


class Backend(Protocol):
    """What `PopulationNetwork` delegates to: one object per population, chosen once."""

    name: str

    def step(self, inputs: NDArray[np.floating]) -> NDArray[np.floating]: ...

    def set_genome(self, slot: int, genome: Genome) -> None: ...

    def set_row(self, slot: int, store: GenomeStore, row: int) -> None: ...

    def clear(self, slot: int) -> None: ...

    def reset(self, slot: int) -> None: ...

    def reset_all(self) -> None: ...

    def slot_state(self, slot: int) -> NDArray[np.floating]: ...

    def set_slot_state(self, slot: int, state: NDArray[np.floating]) -> None: ...

    @property
    def num_connections(self) -> int: ...


class PopulationNetwork:
    """All agents' phenotypes in flat arrays, evaluated one input row per agent in one call.

    Slots `0..N-1` each hold one agent's brain; `set_genome(slot, genome)` or
    `set_row(slot, store, row)` swaps it in O(genome). An empty slot outputs zeros. `dtype` is
    float64 (default) or float32 (for the game).

    `backend`: "numba" (`NumbaBackend`), "numpy" (`NumpyBackend`), or "auto" (the default):
    numba unless `RTNEAT_NO_JIT=1`. In float64 the two agree to rounding (≤1e-12: same sums,
    libm vs numpy `exp`). In float32 the numba kernel is plain float32 arithmetic with
    `kernels.sigmoid32` (≤1e-7 from the exact sigmoid; the same bits on every machine for
    sigmoid, identity and relu nodes), while the numpy backend sums float32 products in float64:
    they agree to ~1e-6.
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
        if backend == "auto":
            backend = "numba" if jit_enabled() else "numpy"
        kind = NumbaBackend if backend == "numba" else NumpyBackend
        self._backend: Backend = kind(
            num_agents, num_inputs, num_outputs, self.dtype, mode == "recurrent"
        )

    @property
    def backend(self) -> str:
        return self._backend.name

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
        return self._backend.step(x)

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
        self._backend.set_genome(slot, genome)

    def set_row(self, slot: int, store: GenomeStore, row: int) -> None:
        """Brain swap from a genome store: `slot` gets the network of the genome in `row`
        (read in this population's mode), evaluated bit for bit as `set_genome` of
        `get_genome(store, row, mode)` would, without building the `Genome`. The caller keeps
        the row's shape right (the core's rows all share the task's inputs and outputs)."""
        self._backend.set_row(slot, store, row)

    def clear(self, slot: int) -> None:
        """Empty `slot`: it outputs zeros until the next swap."""
        self._backend.clear(slot)

    def reset(self, slot: int) -> None:
        """Zero one agent's recurrent state (a new episode for that agent only)."""
        self._backend.reset(slot)

    def reset_all(self) -> None:
        """Zero every agent's recurrent state."""
        self._backend.reset_all()

    def slot_state(self, slot: int) -> NDArray[np.floating]:
        """What one agent's next recurrent step depends on beside its inputs: a `(2, cells)`
        copy of its value cells after the last step and the step before, in the backend's own
        cell order (`PopulationNetwork.backend`: a state is put back only under the same
        backend, into a slot holding the same genome)."""
        return self._backend.slot_state(slot)

    def set_slot_state(self, slot: int, state: NDArray[np.floating]) -> None:
        """Put back a `slot_state` (of the same backend and genome): the agent then steps
        bit for bit as the one it was taken from. ValueError if its shape does not fit."""
        expected = self._backend.slot_state(slot).shape
        values = np.asarray(state, dtype=self.dtype)
        if values.shape != expected:
            raise ValueError(
                f"slot {slot}: a recurrent state of shape {values.shape}, its network has {expected}"
            )
        self._backend.set_slot_state(slot, values)

    @property
    def num_connections(self) -> int:
        """Enabled connections of all agents together (the work of one `activate`)."""
        return self._backend.num_connections
