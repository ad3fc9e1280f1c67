"""The genome loop through the compiled kernel, for NEAT genomes (thesis fig. 11, eq. 9).

`PackedGenomeLoop` keeps every slot's genes in padded 2D arrays, rewriting a row only when that
slot's genes changed, and answers the genome loop with one kernel call. Its labels equal the
sequential dict-based loop's exactly (same distances, bit for bit), so `Speciation` may use either.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from rtneat.genome.distance import GeneArrays, gene_arrays
from rtneat.genome.genome import Genome
from rtneat.genome.kernels import genome_loop


class PackedRows:
    """Padded rows of gene arrays; a row is rewritten only when handed a different GeneArrays."""

    def __init__(self, rows: int, width: int = 16) -> None:
        self._allocate(rows, width)

    def _allocate(self, rows: int, width: int) -> None:
        self.sorted_innovations = np.zeros((rows, width), dtype=np.int64)
        self.sorted_weights = np.zeros((rows, width), dtype=np.float64)
        self.rank = np.zeros((rows, width), dtype=np.int64)
        self.length = np.zeros(rows, dtype=np.int64)
        self.owner: list[GeneArrays | None] = [None] * rows

    @property
    def width(self) -> int:
        return int(self.rank.shape[1])

    def _widen(self, width: int) -> None:
        """Keep every row's contents, with room for `width` genes per row."""
        for name in ("sorted_innovations", "sorted_weights", "rank"):
            old = getattr(self, name)
            wide = np.zeros((old.shape[0], width), dtype=old.dtype)
            wide[:, : old.shape[1]] = old
            setattr(self, name, wide)

    def set(self, row: int, arrays: GeneArrays) -> None:
        if self.owner[row] is arrays:
            return
        n = len(arrays.genes)
        if n > self.width:
            self._widen(max(n, 2 * self.width))
        self.sorted_innovations[row, :n] = arrays.sorted_innovations
        self.sorted_weights[row, :n] = arrays.sorted_weights
        self.rank[row, :n] = arrays.rank
        self.length[row] = n
        self.owner[row] = arrays

    def fill(self, genomes: Sequence[Genome]) -> PackedRows:
        """Rows 0..len-1 hold `genomes` (the row count follows the number of genomes)."""
        if len(genomes) != len(self.owner):
            self._allocate(len(genomes), self.width)
        owner = self.owner
        for row, genome in enumerate(genomes):
            cached = genome.gene_arrays_cache
            # The common case inline: this row already holds the genome's still-valid arrays.
            if (
                cached is None
                or cached is not owner[row]
                or cached.genes != tuple(genome.connections.values())
            ):
                self.set(row, gene_arrays(genome))
        return self

    def columns(
        self, rows: slice = slice(None)
    ) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.int64], NDArray[np.int64]]:
        """The kernel's arrays for `rows` (views: all rows by default)."""
        return (
            self.sorted_innovations[rows],
            self.sorted_weights[rows],
            self.rank[rows],
            self.length[rows],
        )


class PackedGenomeLoop:
    """Compiled genome loop over NEAT genomes with eq. 9's coefficients."""

    def __init__(self, c1: float, c2: float, c3: float, size: int) -> None:
        self.coefficients = (float(c1), float(c2), float(c3))
        self.slots = PackedRows(size)
        self.representatives = PackedRows(0)
        self._representative_ids: list[int] = []
        self._representative_refs: list[Genome] = []

    @property
    def ready(self) -> bool:
        return genome_loop.compiled is not None

    def labels(
        self, genomes: Sequence[Genome], representatives: Sequence[Genome], threshold: float
    ) -> NDArray[np.int64]:
        """The genome loop's label of each genome: representative index, or R + k for new ones."""
        self.slots.fill(genomes)
        return self._run(self.slots.columns(), representatives, threshold)

    def label(
        self, slot: int, genome: Genome, representatives: Sequence[Genome], threshold: float
    ) -> int:
        """The label of one genome, the new occupant of `slot`: its row is written once, here,
        and is already current when the next whole-population `labels` reads it."""
        self.slots.set(slot, gene_arrays(genome))
        return int(
            self._run(self.slots.columns(slice(slot, slot + 1)), representatives, threshold)[0]
        )

    def _run(
        self,
        rows: tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.int64], NDArray[np.int64]],
        representatives: Sequence[Genome],
        threshold: float,
    ) -> NDArray[np.int64]:
        kernel = genome_loop.compiled
        assert kernel is not None, "check `ready` first"
        # Representatives are snapshots Speciation owns and never mutates: the same objects in
        # the same order are the same rows.
        if [id(r) for r in representatives] != self._representative_ids:
            self.representatives.fill(representatives)
            self._representative_ids = [id(r) for r in representatives]
            self._representative_refs = list(representatives)  # keep ids from being reused
        reps = self.representatives.columns()
        return kernel(*rows, *reps, float(threshold), *self.coefficients)
