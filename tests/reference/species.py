"""Speciation, fitness sharing and the dynamic compatibility threshold (thesis §2.8, fig. 11)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Generic, Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray

from rtneat.config import SpeciationConfig

G = TypeVar("G")
Distance = Callable[[Any, Any], float]


class GenomeLoop(Protocol):
    """A compiled genome loop (`evolution.packed.PackedGenomeLoop`), exact like the Python one."""

    @property
    def ready(self) -> bool: ...

    def labels(
        self, genomes: Sequence[Any], representatives: Sequence[Any], threshold: float
    ) -> NDArray[np.int64]: ...

    def label(
        self, slot: int, genome: Any, representatives: Sequence[Any], threshold: float
    ) -> int: ...


@dataclass
class Species(Generic[G]):
    """A niche: a representative genome (a snapshot, not a live agent) and its member slots."""

    id: int
    representative: G
    members: set[int] = field(default_factory=set)


class Speciation(Generic[G]):
    """Species of a fixed-size population of slots, with the threshold held near a target."""

    def __init__(
        self,
        config: SpeciationConfig,
        size: int,
        target_species: int,
        genome_loop: GenomeLoop | None = None,
    ) -> None:
        self.config = config
        self.genome_loop = genome_loop  # used whenever compiled: same labels, far fewer µs
        self.target_species = target_species
        self.threshold = config.threshold
        self.species: dict[int, Species[G]] = {}
        self.species_of: NDArray[np.int64] = np.full(size, -1, dtype=np.int64)
        self.next_id = 0

    def assign(self, slot: int, genome: G, distance: Distance, copy: Callable[[G], G]) -> int:
        """The genome loop for one genome: first species within δt, else a new species."""
        loop = self.genome_loop
        if loop is not None and loop.ready:
            existing = list(self.species.values())
            reps = [s.representative for s in existing]
            label = loop.label(slot, genome, reps, self.threshold)
            species = existing[label] if label < len(existing) else self._found(genome, copy)
        else:
            for species in self.species.values():
                if distance(genome, species.representative) < self.threshold:
                    break
            else:
                species = self._found(genome, copy)
        species.members.add(slot)
        self.species_of[slot] = species.id
        return species.id

    def _found(self, genome: G, copy: Callable[[G], G]) -> Species[G]:
        species = Species(self.next_id, copy(genome))
        self.species[species.id] = species
        self.next_id += 1
        return species

    def remove(self, slot: int) -> None:
        """Take a slot out of its species; a species left empty goes extinct."""
        sid = int(self.species_of[slot])
        if sid < 0:
            return
        species = self.species[sid]
        species.members.discard(slot)
        if not species.members:
            del self.species[sid]
        self.species_of[slot] = -1

    def respeciate(
        self,
        genomes: Sequence[G],
        distance: Distance,
        copy: Callable[[G], G],
        rng: np.random.Generator,
    ) -> None:
        """Whole-population genome loop against the current representatives (thesis §2.9 step 5).

        Species that keep members get a fresh representative drawn from them; empty ones go.
        """
        for species in self.species.values():
            species.members.clear()
        self.species_of[:] = -1
        loop = self.genome_loop
        if loop is not None and loop.ready:
            self._assign_all(genomes, loop, copy)
        else:
            for slot, genome in enumerate(genomes):
                self.assign(slot, genome, distance, copy)
        for sid in [sid for sid, s in self.species.items() if not s.members]:
            del self.species[sid]
        self._draw_representatives(genomes, copy, rng)

    def _draw_representatives(
        self, genomes: Sequence[G], copy: Callable[[G], G], rng: np.random.Generator
    ) -> None:
        """Each species' new representative: a uniform draw among its members, sorted by slot."""
        if len(genomes) < 1_000:
            for species in self.species.values():
                members = sorted(species.members)
                species.representative = copy(genomes[members[int(rng.integers(len(members)))]])
            return
        order = np.argsort(self.species_of, kind="stable")  # slots grouped by species, ascending
        ids, starts = np.unique(self.species_of[order], return_index=True)
        ends = [*starts[1:].tolist(), len(order)]
        bounds = dict(zip(ids.tolist(), zip(starts.tolist(), ends, strict=True), strict=True))
        for species in self.species.values():
            start, end = bounds[species.id]  # its members, sorted, are order[start:end]
            chosen = int(order[start + int(rng.integers(end - start))])
            species.representative = copy(genomes[chosen])

    def _assign_all(self, genomes: Sequence[G], loop: GenomeLoop, copy: Callable[[G], G]) -> None:
        """The whole genome loop in one compiled call, then the same species bookkeeping."""
        existing = list(self.species.values())
        labels = loop.labels(genomes, [s.representative for s in existing], self.threshold)
        for label in np.unique(labels[labels >= len(existing)]).tolist():  # founders, in order
            founder = int(np.argmax(labels == label))
            existing.append(self._found(genomes[founder], copy))
        ids = np.array([s.id for s in existing], dtype=np.int64)
        self.species_of[: len(genomes)] = ids[labels]
        for slot, label in enumerate(labels.tolist()):
            existing[label].members.add(slot)

    def adjust_threshold(self) -> None:
        """Nudge δt by one step toward the target species count, never below the floor."""
        count = len(self.species)
        if count < self.target_species:
            self.threshold = max(
                self.config.threshold_floor, self.threshold - self.config.threshold_step
            )
        elif count > self.target_species:
            self.threshold += self.config.threshold_step

    def sizes_per_slot(self) -> NDArray[np.int64]:
        """|species(i)| for every slot i (unassigned slots count the unassigned)."""
        labels = self.species_of + 1  # 0: unassigned
        return np.bincount(labels)[labels]

    def mean_fitness(self, fitness: NDArray[np.float64], ids: list[int]) -> NDArray[np.float64]:
        """F̄_k of each species in `ids` (thesis §2.9 step 3): the members' raw fitness, summed in
        slot order, over their count."""
        labels = self.species_of + 1
        index = np.array(ids, dtype=np.int64) + 1
        return np.bincount(labels, weights=fitness)[index] / np.bincount(labels)[index]

    def to_dict(self, encode: Callable[[G], dict[str, Any]]) -> dict[str, Any]:
        return {
            "threshold": self.threshold,
            "next_id": self.next_id,
            "species": [
                {
                    "id": s.id,
                    "representative": encode(s.representative),
                    "members": sorted(s.members),
                }
                for s in self.species.values()
            ],
        }

    def load_dict(self, data: dict[str, Any], decode: Callable[[dict[str, Any]], G]) -> None:
        self.threshold = float(data["threshold"])
        self.next_id = int(data["next_id"])
        self.species = {}
        self.species_of[:] = -1
        for item in data["species"]:
            species = Species(int(item["id"]), decode(item["representative"]), set(item["members"]))
            self.species[species.id] = species
            for slot in species.members:
                self.species_of[slot] = species.id


def adjusted_fitness(fitness: NDArray[np.float64], sizes: NDArray[np.int64]) -> NDArray[np.float64]:
    """Explicit fitness sharing f'_i = f_i / |species(i)| (thesis eq. 10)."""
    return fitness / sizes
