"""Generational NEAT (Stanley & Miikkulainen 2002, §3.3–§4.1) on the rtNEAT core, compiled.

`next_generation(core, lineage)` replaces the whole scored population at once, with the core's
own parts: explicit fitness sharing (eq. 10), so a species' summed adjusted fitness is its mean
raw fitness and its share of the |P| offspring is eq. 12's; the champion of each species of at
least `elitism_min_size` members copied unchanged; parents from each species' top
`survival_threshold` (`parent_ranks`), with a second parent from another species at the
interspecies mating rate; `breed` (crossover or copy, then the NEAT mutator); species that get
no offspring go extinct, δt takes one step toward the target (`adjust_threshold`) and the new
generation is speciated against the representatives drawn from the last (`respeciate`).
A species whose best raw fitness has not risen for `stagnation` generations has no offspring,
unless it holds the population's best genome.

Children are bred into the nursery, rows |P|+1 … 2|P| of the store (row |P| keeps the run's
best genome), while the parents stay in rows 0 … |P|-1, then moved into the slots unscored.
A generation is |P| births and |P| ticks: `reproductions` counts evaluations for both loops.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from rtneat.evolution.core import Core, breed, numpy_sum, parent_ranks
from rtneat.evolution.speciation import _drop, adjust_threshold, respeciate
from rtneat.genome.store import copy_row
from rtneat.jit import jit
from rtneat.structs import Struct, struct


class NeatParams(NamedTuple):
    """`[neat]`'s settings as compiled code reads them."""

    elitism_min_size: int
    stagnation: int
    interspecies_rate: float


@struct
class Lineage(Struct):
    """Per species id: the best raw fitness its members have had (`best`, -1 before its first
    generation) and the generation that raised it (`improved`); `params`; `pending[0]` is 1
    while a generation's schedule is still to run (the stores had to grow first)."""

    best: np.ndarray
    improved: np.ndarray
    params: NeatParams
    pending: np.ndarray


@jit
def note_progress(core: Core, lineage: Lineage, generation: int) -> None:
    """Each species' best raw fitness so far, and the generation it last rose."""
    species, fitness = core.species, core.agents.fitness
    of = species.of
    for slot in range(fitness.shape[0]):
        sid = of[slot]
        if fitness[slot] > lineage.best[sid]:
            lineage.best[sid] = fitness[slot]
            lineage.improved[sid] = generation


@jit
def offspring_counts(core: Core, lineage: Lineage, generation: int) -> Any:
    """Offspring of each species (by position), |P| in all, in proportion to its summed adjusted
    fitness Σ f_i/|S| (eq. 10), its members' raw fitness summed in slot order over their count;
    none for a stagnant species (unless it holds the first slot of the best raw fitness); each
    share's whole part, then one more to the largest remainders (ties to the earlier species);
    equal shares when every allowed sum is 0."""
    species, fitness = core.species, core.agents.fitness
    size, count, of = fitness.shape[0], species.count[0], species.of
    sums = np.zeros(count)
    sizes = np.empty(count, dtype=np.int64)
    for k in range(count):
        sizes[k] = species.members[species.ids[k]]
    for slot in range(size):
        sums[species.pos[of[slot]]] += fitness[slot]
    champion = species.pos[of[np.argmax(fitness)]]
    stagnation = lineage.params.stagnation
    allowed = np.empty(count, dtype=np.bool_)
    for k in range(count):
        idle = generation - lineage.improved[species.ids[k]]
        allowed[k] = k == champion or stagnation == 0 or idle < stagnation
    share = np.where(allowed, sums / sizes, 0.0)
    total = numpy_sum(share)
    if not total > 0:
        share = np.where(allowed, 1.0, 0.0)
        total = numpy_sum(share)
    quota = size * share / total
    counts = np.floor(quota).astype(np.int64)
    remainder = np.where(allowed, quota - counts, -1.0)
    left = size - np.sum(counts)
    order = np.argsort(-remainder, kind="mergesort")
    for t in range(left):
        counts[order[t]] += 1
    return counts


@jit
def ranked_members(core: Core) -> Any:
    """Each species' members best first by raw fitness, ties to the lower slot, one species
    after another in position order: (slots, start of each species' run, its length)."""
    species, fitness = core.species, core.agents.fitness
    count, of = species.count[0], species.of
    sizes = np.empty(count, dtype=np.int64)
    for k in range(count):
        sizes[k] = species.members[species.ids[k]]
    start = np.zeros(count, dtype=np.int64)
    for k in range(1, count):
        start[k] = start[k - 1] + sizes[k - 1]
    slots = np.empty(fitness.shape[0], dtype=np.int64)
    filled = start.copy()
    for slot in range(fitness.shape[0]):
        k = species.pos[of[slot]]
        slots[filled[k]] = slot
        filled[k] += 1
    for k in range(count):
        members = slots[start[k] : start[k] + sizes[k]]
        slots[start[k] : start[k] + sizes[k]] = members[
            np.argsort(-fitness[members], kind="mergesort")
        ]
    return slots, start, sizes


@jit(inline=True)
def _pool_pick(rank: int, slots: Any, start: Any, k: int) -> int:
    return slots[start[k] + rank]


@jit
def next_generation(core: Core, lineage: Lineage) -> None:
    """The scored population's offspring in its slots, unscored (fitness 0), speciated; |P|
    more reproductions and ticks (see the module's docstring)."""
    pop, species, agents, params, rng = core.pop, core.species, core.agents, core.params, core.rng
    size = agents.fitness.shape[0]
    generation = agents.reproductions[0] // size
    note_progress(core, lineage, generation)
    counts = offspring_counts(core, lineage, generation)
    slots, start, sizes = ranked_members(core)
    for slot in range(size):  # crossover reads the parents' fitness off their rows
        pop.fitness[slot] = agents.fitness[slot]
    count = species.count[0]
    rate, elite = lineage.params.interspecies_rate, lineage.params.elitism_min_size
    row = size + 1
    for k in range(count):
        n = counts[k]
        if n > 0 and sizes[k] >= elite:
            copy_row(pop, _pool_pick(0, slots, start, k), pop, row)
            row += 1
            n -= 1
        for _ in range(n):
            first, second = parent_ranks(sizes[k], params, rng)
            mate = -1 if second < 0 else _pool_pick(second, slots, start, k)
            if rate > 0.0 and count > 1 and rng.random() < rate:
                other = rng.integers(0, count - 1)
                other = other if other < k else other + 1
                keep = max(1, math.ceil(params.survival_threshold * sizes[other]))
                mate = _pool_pick(rng.integers(0, keep), slots, start, other)
            if mate < 0:
                parents = np.empty(1, dtype=np.int64)
            else:
                parents = np.empty(2, dtype=np.int64)
                parents[1] = mate
            parents[0] = _pool_pick(first, slots, start, k)
            breed(core, parents, row)
            row += 1
    for k in range(count - 1, -1, -1):  # a species without offspring goes extinct
        if counts[k] == 0:
            species.members[species.ids[k]] = 0
            _drop(species, k)
    for slot in range(size):
        copy_row(pop, size + 1 + slot, pop, slot)
        pop.fitness[slot] = np.nan
        agents.fitness[slot] = 0.0
    agents.reproductions[0] += size
    agents.ticks[0] += size
    adjust_threshold(species, params.target_species, params.threshold_floor,
                     params.threshold_step)  # fmt: skip
    respeciate(pop, species, params, core.dense, rng)
