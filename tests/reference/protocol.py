"""The small genome protocol the rtNEAT loop runs on (SPEC §4), and its NEAT implementation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

import numpy as np

from reference.crossover import crossover
from reference.distance import compatibility_distance
from rtneat.config import SpeciationConfig
from rtneat.genome.genome import Genome

G = TypeVar("G")


class HasFitness(Protocol):
    """A genome as the loop sees it: raw fitness written before crossover, None for a newborn."""

    fitness: float | None


class Mutator(Protocol):
    def mutate(self, genome: Any, rng: np.random.Generator) -> list[str]: ...


class GenomeOps(Protocol[G]):
    """What the loop needs of a genome type: speciation, reproduction and copying.

    Every genome carries a `fitness` attribute (the loop writes raw fitness there before
    crossover, which reads it to find the fitter parent).
    """

    def distance(self, a: G, b: G) -> float: ...

    def crossover(self, a: G, b: G, rng: np.random.Generator) -> G: ...

    def mutate(self, genome: G, rng: np.random.Generator) -> list[str]: ...

    def copy(self, genome: G) -> G: ...


@dataclass
class NeatOps:
    """NEAT genomes: eq. 9 distance, blended crossover and a switchable mutator (SPEC §6)."""

    speciation: SpeciationConfig
    mutator: Mutator
    weight_blend_factor: float

    def distance(self, a: Genome, b: Genome) -> float:
        s = self.speciation
        return compatibility_distance(a, b, s.c1, s.c2, s.c3)

    def crossover(self, a: Genome, b: Genome, rng: np.random.Generator) -> Genome:
        return crossover(a, b, self.weight_blend_factor)

    def mutate(self, genome: Genome, rng: np.random.Generator) -> list[str]:
        return self.mutator.mutate(genome, rng)

    def copy(self, genome: Genome) -> Genome:
        return genome.copy()
