"""Generational NEAT (Stanley & Miikkulainen 2002, §3.3–§4.1) over `Genome` dicts, readable.

The oracle of `rtneat.evolution.generation` and `experiments.runner.GenerationalRun`:
the same population, species and operators as the reference rtNEAT (`RtNeat`'s), replaced a
whole generation at a time; `GenerationalRun.checkpoint_state()` must equal the shipped
`GenerationalRun`'s, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np

from reference.protocol import GenomeOps, HasFitness
from reference.rtneat import RtNeat
from reference.run import Run
from rtneat.config import Config, NeatConfig, PopulationConfig, SpeciationConfig

G = TypeVar("G", bound=HasFitness)


class Neat(RtNeat[G]):
    """A population that breeds a whole generation at once (`generation()`)."""

    def __init__(
        self,
        genomes: Sequence[G],
        ops: GenomeOps[G],
        population: PopulationConfig,
        speciation: SpeciationConfig,
        neat: NeatConfig,
        rng: np.random.Generator,
        *,
        min_lifetime: float,
    ) -> None:
        super().__init__(genomes, ops, population, speciation, rng, min_lifetime=min_lifetime)
        self.neat = neat
        self.best: dict[int, float] = {}  # species id -> the best raw fitness of its members
        self.improved: dict[int, int] = {}  # species id -> the generation that raised it
        self.stagnant = 0  # species denied offspring for stagnation, over the run (for tests)
        self.interspecies = 0  # children of two species, over the run (for tests)

    def generation(self) -> None:
        """The scored population's offspring, unscored, speciated against the last one's
        representatives."""
        size, fitness = self.size, self.fitness
        generation = self.reproductions // size
        ids = list(self.speciation.species)
        members = {sid: sorted(self.speciation.species[sid].members) for sid in ids}
        for sid in ids:  # a species' best so far, and when it last rose
            top = max(fitness[s] for s in members[sid])
            if top > self.best.get(sid, -1.0):
                self.best[sid] = float(top)
                self.improved[sid] = generation
        counts = self._offspring_counts(ids, generation)
        pools = {sid: [s for _, s in sorted((-fitness[s], s) for s in members[sid])] for sid in ids}
        for slot, genome in enumerate(self.genomes):  # crossover reads fitness off the genomes
            genome.fitness = float(fitness[slot])
        children: list[G] = []
        for k, sid in enumerate(ids):
            n, pool = int(counts[k]), pools[sid]
            if n > 0 and len(pool) >= self.neat.elitism_min_size:
                champion = self.ops.copy(self.genomes[pool[0]])  # unchanged, to be scored again
                champion.fitness = None
                children.append(champion)
                n -= 1
            for _ in range(n):
                children.append(self._child(k, ids, pools))
        for k, sid in enumerate(ids):
            if counts[k] == 0:  # no offspring: extinct
                del self.speciation.species[sid]
        self.genomes = children
        self.fitness[:] = 0.0
        self.reproductions += size
        self.ticks += size
        self.speciation.adjust_threshold()
        self.speciation.respeciate(self.genomes, self.ops.distance, self.ops.copy, self.rng)

    def _offspring_counts(self, ids: list[int], generation: int) -> np.ndarray:
        """|P| offspring in proportion to each species' summed f' (its mean raw fitness), none
        for a stagnant species but the best genome's; whole parts, then the largest remainders."""
        size, stagnation = self.size, self.neat.stagnation
        champion = int(self.species_of[int(np.argmax(self.fitness))])
        allowed = np.array(
            [
                sid == champion or stagnation == 0 or generation - self.improved[sid] < stagnation
                for sid in ids
            ]
        )
        share = np.where(allowed, self.speciation.mean_fitness(self.fitness, ids), 0.0)
        total = share.sum()
        if not total > 0:
            share = np.where(allowed, 1.0, 0.0)
            total = share.sum()
        self.stagnant += int(np.count_nonzero(~allowed))
        quota = size * share / total
        counts = np.floor(quota).astype(np.int64)
        remainder = np.where(allowed, quota - counts, -1.0)
        for k in np.argsort(-remainder, kind="mergesort")[: size - int(counts.sum())]:
            counts[k] += 1
        return counts

    def _child(self, k: int, ids: list[int], pools: dict[int, list[int]]) -> G:
        """A child of species k: parents from its top `survival_threshold` (the second, at the
        interspecies rate, from the top of another species), crossover or a copy, mutated."""
        pool, rng = pools[ids[k]], self.rng
        keep = max(1, math.ceil(self.population.survival_threshold * len(pool)))
        first = int(rng.integers(keep))
        parents = [pool[first]]
        if keep >= 2 and rng.random() < self.population.crossover_prob:
            j = int(rng.integers(keep - 1))
            parents.append(pool[j if j < first else j + 1])
        rate = self.neat.interspecies_mating_rate
        if rate > 0 and len(ids) > 1 and rng.random() < rate:
            other = int(rng.integers(len(ids) - 1))
            other_pool = pools[ids[other if other < k else other + 1]]
            kept = max(1, math.ceil(self.population.survival_threshold * len(other_pool)))
            parents = [parents[0], other_pool[int(rng.integers(kept))]]
            self.interspecies += 1
        if len(parents) == 2:
            child = self.ops.crossover(self.genomes[parents[0]], self.genomes[parents[1]], rng)
        else:
            child = self.ops.copy(self.genomes[parents[0]])
        self.ops.mutate(child, rng)
        child.fitness = None
        return child

    def lineage(self) -> dict[str, Any]:
        return {
            "species": [
                {"id": sid, "best": self.best.get(sid, -1.0), "improved": self.improved.get(sid, 0)}
                for sid in self.speciation.species
            ]
        }


class GenerationalRun(Run):
    """The reference run, a generation a step: score all, then the schedule, one metrics row."""

    def __init__(self, config: Config, seed: int, out_dir: Any) -> None:
        super().__init__(config, seed, out_dir)
        # The same initial population, scores, ages and species, driven by generations.
        loop = self.loop
        neat: Neat[Any] = Neat(loop.genomes, loop.ops, config.population, config.speciation,
                               config.neat, loop.rng, min_lifetime=loop.min_lifetime)  # fmt: skip
        neat.fitness[:] = loop.fitness
        neat.age[:] = loop.age
        self.loop = neat
        self.metrics = [self._numbered(row) for row in self.metrics]

    def _numbered(self, row: dict[str, Any]) -> dict[str, Any]:
        first, *rest = row.items()
        return dict([first, ("generation", row["reproduction"] // self.loop.size), *rest])

    def step(self) -> None:
        loop = self.loop
        assert isinstance(loop, Neat)
        loop.generation()
        for slot in range(loop.size):
            loop.set_fitness(slot, self.problem.evaluate(loop.genomes[slot]))
            self._track_best([slot])
        self._run_hooks()
        self._record()
        self.metrics[-1] = self._numbered(self.metrics[-1])

    def advance(self, budget: int, reporter: Any = None, on_checkpoint: Any = None) -> None:
        """Whole generations while one more fits within `budget` births."""
        while self.loop.reproductions + self.loop.size <= budget and not self.solved:
            self.step()

    def checkpoint_state(self) -> dict[str, Any]:
        assert isinstance(self.loop, Neat)
        return {**super().checkpoint_state(), "lineage": self.loop.lineage()}
