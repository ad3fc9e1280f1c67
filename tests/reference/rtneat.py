"""The rtNEAT replacement loop (thesis §2.9, fig. 12; Stanley et al. 2005)."""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from itertools import accumulate
from typing import Any, Generic, TypeVar

import numpy as np
from numpy.typing import NDArray

from reference.protocol import GenomeOps, HasFitness
from reference.species import Speciation, adjusted_fitness
from rtneat.config import PopulationConfig, SpeciationConfig
from rtneat.errors import FitnessError

G = TypeVar("G", bound=HasFitness)


def roulette(probabilities: NDArray[np.float64], rng: np.random.Generator) -> int:
    """`rng.choice(len(p), p=p)` exactly (same single uniform draw, same cdf), without its checks.

    `probabilities` must already be valid (non-negative, summing to 1), as eq. 12's are.
    """
    cdf = list(accumulate(probabilities.tolist()))  # sequential sums, as np.cumsum
    last = cdf[-1]
    return bisect_right([c / last for c in cdf], rng.random())  # = searchsorted(side="right")


SORT_BELOW = 64  # species smaller than this are sorted; larger ones use `ranked_slots`


def ranked_slots(
    members: NDArray[np.intp], fitness: NDArray[np.float64], ranks: Sequence[int]
) -> tuple[int, ...]:
    """`sorted(members, key=-fitness)[r]` for each r in `ranks` (ties by slot), in O(n).

    `members` must be ascending. One partition puts every asked rank's value in place; a rank's
    slot is then found among the members with that value, in slot order.
    """
    keys = -fitness
    part = np.partition(keys, sorted(set(ranks)))
    slots = []
    for r in ranks:
        value = part[r]
        before = int(np.count_nonzero(keys < value))
        ties = np.flatnonzero(keys == value)
        slots.append(int(members[ties[r - before]]))
    return tuple(slots)


def replacement_interval(min_lifetime: float, size: int, ineligible_fraction: float) -> float:
    """Ticks between replacements n = m / (|P|·I) (thesis eq. 11); below 1 means several a tick."""
    return min_lifetime / (size * ineligible_fraction)


@dataclass(frozen=True)
class Replacement:
    """What one replacement did: the freed slot, the removed agent's and the parents' slots."""

    slot: int
    removed_fitness: float
    parent_species: int
    parents: tuple[int, ...]
    child_species: int


# What runs after each replacement (a mutation schedule, SPEC §5): it may change genomes in place
# and returns the slots it changed, so the caller re-scores them (XOR) or swaps brains (game).
ReplacementHook = Callable[["RtNeat[Any]", np.random.Generator], list[int]]


class RtNeat(Generic[G]):
    """A fixed population of agent slots evolving one replacement at a time.

    Raw fitness lives in `fitness` (the task writes it, through `set_fitness` or directly for
    batched tasks followed by `check_fitness`); `age` counts ticks since each slot's last birth.
    The loop knows genomes only through `GenomeOps`, so networks and the thesis's vector agents
    (§4.1) run through the same code.

    Cost: a replacement is O(|P|) numpy work plus O(genome) Python work; re-speciation every
    K replacements is O(|P|·species) by nature, so K defaults to |P|/10 ("auto"; 5 at the
    thesis's |P| = 50), which keeps its cost per replacement constant as |P| grows.
    """

    def __init__(
        self,
        genomes: Sequence[G],
        ops: GenomeOps[G],
        population: PopulationConfig,
        speciation: SpeciationConfig,
        rng: np.random.Generator,
        *,
        min_lifetime: float,
    ) -> None:
        if len(genomes) < 2:
            raise ValueError("rtNEAT needs at least two agents")
        self.ops = ops
        self.population = population
        self.rng = rng
        self.genomes: list[G] = list(genomes)
        size = len(self.genomes)
        self.fitness: NDArray[np.float64] = np.zeros(size)
        self.age: NDArray[np.int64] = np.zeros(size, dtype=np.int64)
        self.min_lifetime = min_lifetime
        # Replacements per tick, exact: eq. 11's n may be fractional, and summing floats drifts.
        self._rate = (
            Fraction(size) * Fraction(population.ineligible_fraction) / Fraction(min_lifetime)
            if min_lifetime > 0
            else Fraction(1)
        )
        self.ticks = 0
        self.reproductions = 0
        self.threshold_every = speciation.every(speciation.threshold_every, size)
        self.respeciate_every = speciation.every(speciation.respeciate_every, size)
        self.speciation: Speciation[G] = Speciation(speciation, size, population.target_species)
        for slot, genome in enumerate(self.genomes):
            self.speciation.assign(slot, genome, ops.distance, ops.copy)

    @property
    def size(self) -> int:
        return len(self.genomes)

    @property
    def species_of(self) -> NDArray[np.int64]:
        return self.speciation.species_of

    def set_fitness(self, slot: int, value: float) -> None:
        if not (math.isfinite(value) and value >= 0.0):
            raise FitnessError(f"agent {slot}: fitness {value!r} is not a finite number ≥ 0")
        self.fitness[slot] = value
        self.genomes[slot].fitness = float(value)

    def check_fitness(self) -> None:
        """Validate the whole fitness array after a batched write (game), naming a bad agent."""
        bad = ~(np.isfinite(self.fitness) & (self.fitness >= 0.0))
        if bad.any():
            slot = int(np.flatnonzero(bad)[0])
            raise FitnessError(
                f"agent {slot}: fitness {self.fitness[slot]!r} is not a finite number ≥ 0"
            )

    def adjusted_fitness(self) -> NDArray[np.float64]:
        """f' for every agent (eq. 10)."""
        return adjusted_fitness(self.fitness, self.speciation.sizes_per_slot())

    def eligible(self) -> NDArray[np.bool_]:
        """Agents alive at least the minimum lifetime m: only they may be removed."""
        return self.age >= self.min_lifetime

    def tick(self) -> list[Replacement]:
        """Advance one tick: ages grow, and replacements happen on eq. 11's schedule."""
        self.ticks += 1
        self.age += 1
        due = math.floor(self.ticks * self._rate) - math.floor((self.ticks - 1) * self._rate)
        done = []
        for _ in range(due):
            replacement = self.replace()
            if replacement is not None:
                done.append(replacement)
        return done

    def reproduce(self) -> Replacement | None:
        """Non-real-time tasks (XOR): fitness is known at birth, so one tick is one replacement."""
        self.ticks += 1
        self.age += 1
        return self.replace()

    def replace(self) -> Replacement | None:
        """One rtNEAT replacement (thesis §2.9 steps 1–6); None when no agent is old enough."""
        eligible = self.eligible()
        if not eligible.any():
            return None
        adjusted = self.adjusted_fitness()  # step 1
        slot = int(np.argmin(np.where(eligible, adjusted, np.inf)))  # step 2: first of the lowest
        removed_fitness = float(self.fitness[slot])
        self.speciation.remove(slot)
        parent_species = self._choose_parent_species()  # steps 3-4
        parents = self._choose_parents(parent_species)
        for p in parents:  # crossover reads fitness off the genomes; batched tasks skip set_fitness
            self.genomes[p].fitness = float(self.fitness[p])
        if len(parents) == 2:
            child = self.ops.crossover(self.genomes[parents[0]], self.genomes[parents[1]], self.rng)
        else:
            child = self.ops.copy(self.genomes[parents[0]])
        self.ops.mutate(child, self.rng)
        child.fitness = None
        self.genomes[slot] = child  # step 6: the body keeps its slot, the brain changes
        self.fitness[slot] = 0.0
        self.age[slot] = 0
        child_species = self.speciation.assign(slot, child, self.ops.distance, self.ops.copy)  # 5
        self.reproductions += 1
        if self.reproductions % self.threshold_every == 0:
            self.speciation.adjust_threshold()
        if self.respeciate_every and self.reproductions % self.respeciate_every == 0:
            self.speciation.respeciate(self.genomes, self.ops.distance, self.ops.copy, self.rng)
            child_species = int(self.species_of[slot])
        return Replacement(slot, removed_fitness, parent_species, parents, child_species)

    def _choose_parent_species(self) -> int:
        """Roulette over species by average raw fitness, Pr(S_k) = F̄_k / ΣF̄ (thesis eq. 12)."""
        ids = list(self.speciation.species)
        means = self.speciation.mean_fitness(self.fitness, ids)
        total = means.sum()
        if total > 0:
            index = roulette(means / total, self.rng)
        else:
            index = int(self.rng.integers(len(ids)))
        return ids[index]

    def _choose_parents(self, species_id: int) -> tuple[int, ...]:
        """One or two parents from the top `survival_threshold` of the species by raw fitness."""
        members = self.speciation.species[species_id].members
        keep = max(1, math.ceil(self.population.survival_threshold * len(members)))
        # The pool is the members sorted by fitness, best first, ties by slot (a stable sort).
        # Only its i-th (and j-th) entries are needed: they are drawn first (ranking draws
        # nothing), then looked up, with order statistics in big species.
        i = int(self.rng.integers(keep))
        ranks = [i]
        if keep >= 2 and self.rng.random() < self.population.crossover_prob:
            j = int(self.rng.integers(keep - 1))  # an index into the pool without `first`
            ranks.append(j if j < i else j + 1)
        if len(members) < SORT_BELOW:  # O(species) Python: (-fitness, slot) pairs sort stably
            value = self.fitness.item
            pool = [slot for _, slot in sorted([(-value(s), s) for s in members])]
            return tuple(pool[r] for r in ranks)
        big = np.flatnonzero(self.species_of == species_id)  # O(|P|) numpy, ascending slots
        return ranked_slots(big, self.fitness[big], ranks)

    def to_dict(self, encode: Callable[[G], dict[str, Any]]) -> dict[str, Any]:
        """Everything needed to continue exactly (the RNG state included)."""
        return {
            "genomes": [encode(g) for g in self.genomes],
            "fitness": self.fitness.tolist(),
            "age": self.age.tolist(),
            "ticks": self.ticks,
            "reproductions": self.reproductions,
            "speciation": self.speciation.to_dict(encode),
            "rng": self.rng.bit_generator.state,
        }

    def load_dict(self, data: dict[str, Any], decode: Callable[[dict[str, Any]], G]) -> None:
        genomes = [decode(g) for g in data["genomes"]]
        if len(genomes) != self.size:
            raise ValueError(f"checkpoint holds {len(genomes)} agents, the config {self.size}")
        self.genomes = genomes
        self.fitness = np.array(data["fitness"], dtype=np.float64)
        self.age = np.array(data["age"], dtype=np.int64)
        self.ticks = int(data["ticks"])
        self.reproductions = int(data["reproductions"])
        self.speciation.load_dict(data["speciation"], decode)
        self.rng.bit_generator.state = data["rng"]
