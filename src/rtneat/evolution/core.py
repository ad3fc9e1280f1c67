"""The rtNEAT core (thesis §2.9, fig. 12; Stanley et al. 2005), compiled: one implementation.

The state of a population is a `Core`, a NamedTuple of named arrays that compiled code changes
in place. Its entry points breed children into freed slots; the task writes fitness:

- `reproduce(core)`: steady state (truth tables): one tick, one replacement, the child unscored;
- `tick_ages(core)` then `replace(core)` as often as eq. 11 says: real time (the game);
- `schedule(core)`: the mutation schedule's passes after a replacement (SPEC §5).

A replacement: remove the agent with the lowest adjusted fitness among those alive at least m
ticks (step 2), choose a parent species by eq. 12 (steps 3–4), one or two parents from its top
`survival_threshold` by raw fitness, crossover or copy, mutate, speciate the child (step 5), and
the child takes the freed slot (step 6); δt moves toward the target species count every
`threshold_every` reproductions and the whole population is re-speciated every
`respeciate_every`.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from rtneat.evolution.speciation import (
    SpeciesState,
    adjust_threshold,
    assign,
    remove,
    respeciate,
)
from rtneat.evolution.species_order import (
    EPSILON,
    approximate_sum,
    ensure_order,
    forget_order,
    member_at,
    species_sum,
    worst_listed,
)
from rtneat.genome.crossover import crossover_row
from rtneat.genome.innovation import Registry
from rtneat.genome.store import GenomeStore, copy_row, sort_row
from rtneat.jit import generic, jit
from rtneat.mutation.eda import EdaModel, eda_mutate_row, model_add, model_reset
from rtneat.mutation.neat import MAX_NEW_GENES, MAX_NEW_NODES, MutationParams, mutate_row
from rtneat.structs import Struct, struct


@struct
class Agents(Struct):
    """Per slot: raw fitness (the task writes it) and age in ticks since the last birth; the
    tick and reproduction counters (`ticks[0]`, `reproductions[0]`)."""

    fitness: np.ndarray
    age: np.ndarray
    ticks: np.ndarray
    reproductions: np.ndarray


class LoopParams(NamedTuple):
    """The loop's constants: m (in ticks), the parent pool, eq. 9's coefficients, δt's
    schedule, crossover's blend factor, and the genomes' mode."""

    min_lifetime: float
    survival_threshold: float
    crossover_prob: float
    c1: float
    c2: float
    c3: float
    threshold_floor: float
    threshold_step: float
    target_species: float
    threshold_every: int
    respeciate_every: int
    blend: float
    recurrent: bool


NO_PASS, NEAT_PASS, EDA_PASS = 0, 1, 2
MAX_PASSES = 2  # combined: exploit then explore; unused passes are NO_PASS (one type for all)


@struct
class SchedulePasses(Struct):
    """A schedule as compiled code runs it: pass p mutates rank positions
    `start[p]:stop[p]` (0 = best by f') with its `kind`'s mutator."""

    kind: np.ndarray
    start: np.ndarray
    stop: np.ndarray
    mutation: tuple[MutationParams, MutationParams]
    eda_power: np.ndarray
    eda_structure: np.ndarray
    eda_gate: np.ndarray
    protect_young: bool
    model_size: int
    model_reset: bool


@struct
class RowBounds(Struct):
    """At least the most genes and nodes any slot's genome has: exact when tick `tick[0]`
    began (`has_room` measures them once a tick), raised by each child and schedule mutation
    since; -1: to be measured."""

    tick: np.ndarray
    genes: np.ndarray
    nodes: np.ndarray


def new_bounds() -> RowBounds:
    return RowBounds(np.full(1, -1, np.int64), np.zeros(1, np.int64), np.zeros(1, np.int64))


@struct
class Core(Struct):
    """A population: genomes in `pop` (slot i in row i, row |P| kept for the task's best
    genome), species, agents, the innovation registry, `dense` (NaN but while a
    representative's weights are scattered into it for eq. 9, one entry per innovation), the
    EDA model, the constants, the two Generators (evolution, and the schedule's) and the
    rows' size bounds."""

    pop: GenomeStore
    species: SpeciesState
    agents: Agents
    registry: Registry
    dense: np.ndarray
    model: EdaModel
    params: LoopParams
    mutation: MutationParams
    passes: SchedulePasses
    rng: Any
    schedule_rng: Any
    bounds: RowBounds


@jit
def numpy_sum(values: Any) -> float:
    """`np.sum` of a contiguous float64 array, bit for bit (numpy's pairwise summation)."""
    n = values.shape[0]
    if n < 8:
        total = 0.0
        for k in range(n):
            total += values[k]
        return total
    if n <= 128:
        r = values[:8].copy()
        i = 8
        while i < n - n % 8:
            for j in range(8):
                r[j] += values[i + j]
            i += 8
        total = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        while i < n:
            total += values[i]
            i += 1
        return total
    half = n // 2
    half -= half % 8
    return numpy_sum(values[:half]) + numpy_sum(values[half:])


@jit
def speciate_all(core: Any) -> None:
    """The initial genome loop: every slot in order into the first species within δt."""
    for slot in range(core.agents.fitness.shape[0]):
        assign(core.pop, slot, core.species, core.params, core.dense, 0)


@jit
def worst_eligible(agents: Agents, species: SpeciesState, params: LoopParams) -> int:
    """Step 2: the first slot of the lowest adjusted fitness f' = f / |species| (eq. 10) among
    the agents alive at least m ticks; -1 if none is. (From the tick's species order.)"""
    ensure_order(species, agents, params.min_lifetime)
    return worst_listed(species, agents.fitness)


@jit
def parent_species(species: SpeciesState, fitness: Any, rng: Any) -> int:
    """Roulette over species by mean raw fitness, Pr(S_k) = F̄_k / ΣF̄ (thesis eq. 12); each
    species' fitness summed in slot order, over its size; uniform when every mean is 0. (From
    the tick's species order, as `worst_eligible` built it: the draw is made with each
    species' approximate sum, exactly as with the exact sums unless it falls within the sums'
    error of a boundary, when the exact sums are added up and decide.)"""
    count = species.count[0]
    sums = np.zeros(count)
    sizes = np.zeros(count, dtype=np.int64)
    error = 0.0  # the largest relative error of a species sum
    for k in range(count):
        sid = species.ids[k]
        sizes[k] = species.members[sid]
        value, bound = approximate_sum(species, sid)
        if bound > 0.0 and not (value > 4.0 * bound and value > 1e-290):
            value, bound = species_sum(species, fitness, sid), 0.0
        sums[k] = value
        if bound > 0.0:
            error = max(error, bound / value)
    means = sums / sizes
    total = numpy_sum(means)
    if not total > 0:  # exact: an approximate sum is used only when surely positive
        return species.ids[rng.integers(0, count)]
    u = rng.random()
    # Each sum within relative `error` moves the cdf's boundaries by less than `margin`.
    margin = 8.0 * error + 16.0 * (count + 8) * EPSILON if error > 0.0 else -1.0
    index = _bisect(means, total, u, margin)
    if index < 0:
        for k in range(count):
            sums[k] = species_sum(species, fitness, species.ids[k])
        means = sums / sizes
        index = _bisect(means, numpy_sum(means), u, -1.0)
    return species.ids[index]


@jit
def _bisect(means: Any, total: float, u: float, margin: float) -> int:
    """Eq. 12's species index for the uniform draw `u` (`bisect_right` over the cdf of
    means / total, over its last value); -1 if a boundary lies within `margin` of u."""
    count = means.shape[0]
    cdf = np.empty(count)
    running = 0.0
    for k in range(count):
        running = means[k] / total if k == 0 else running + means[k] / total
        cdf[k] = running
    index = 0
    for k in range(count):
        boundary = cdf[k] / running
        if margin >= 0.0 and abs(boundary - u) <= margin:
            return -1
        if boundary <= u:
            index = k + 1
    return index


@jit
def choose_parents(sid: int, species: SpeciesState, fitness: Any, params: LoopParams,
                   rng: Any) -> Any:  # fmt: skip
    """One or two parents from the species' top `survival_threshold` by raw fitness: the
    members sorted best first, ties by slot, at the ranks drawn (`parent_ranks`). (From the
    tick's species order.)"""
    first, second = parent_ranks(species.members[sid], params, rng)
    parents = np.empty(1 if second < 0 else 2, dtype=np.int64)
    parents[0] = member_at(species, fitness, sid, first)
    if second >= 0:
        parents[1] = member_at(species, fitness, sid, second)
    return parents


@jit(inline=True)
def parent_ranks(members: int, params: LoopParams, rng: Any) -> tuple[int, int]:
    """The ranks of the parents in a species of `members`: one drawn from its top
    `survival_threshold`, and with probability `crossover_prob` a second, different one
    (-1: none)."""
    keep = max(1, math.ceil(params.survival_threshold * members))
    i = rng.integers(0, keep)
    if keep >= 2 and rng.random() < params.crossover_prob:
        j = rng.integers(0, keep - 1)
        return i, (j if j < i else j + 1)
    return i, -1


# -- the same choices by one pass over the slots ------------------------------------------
# Steady state replaces once a tick, so a species order built for it would be used once: these
# read the population directly, as the definitions say, and give the same answers.


@jit
def worst_eligible_scan(agents: Agents, species: SpeciesState, params: LoopParams) -> int:
    """`worst_eligible` by one pass over the slots: the first slot of the lowest f / |species|
    among the agents alive at least m ticks; -1 if none is."""
    fitness, age, of, members = agents.fitness, agents.age, species.of, species.members
    best, found = np.inf, -1
    for slot in range(fitness.shape[0]):
        if age[slot] >= params.min_lifetime:
            value = fitness[slot] / members[of[slot]]
            if found < 0 or value < best:
                best, found = value, slot
    return found


@jit
def parent_species_scan(species: SpeciesState, fitness: Any, rng: Any) -> int:
    """`parent_species` (eq. 12) from exact sums, each species' fitness added up in slot order
    by one pass over the slots."""
    count, of, pos = species.count[0], species.of, species.pos
    sums = np.zeros(count)
    sizes = np.empty(count, dtype=np.int64)
    for k in range(count):
        sizes[k] = species.members[species.ids[k]]
    for slot in range(of.shape[0]):
        if of[slot] >= 0:
            sums[pos[of[slot]]] += fitness[slot]
    means = sums / sizes
    total = numpy_sum(means)
    if not total > 0:
        return species.ids[rng.integers(0, count)]
    return species.ids[_bisect(means, total, rng.random(), -1.0)]


@jit
def choose_parents_scan(sid: int, species: SpeciesState, fitness: Any, params: LoopParams,
                        rng: Any) -> Any:  # fmt: skip
    """`choose_parents` from the species' members gathered in slot order and ranked there."""
    first, second = parent_ranks(species.members[sid], params, rng)
    members = np.empty(species.members[sid], dtype=np.int64)
    n = 0
    for slot in range(species.of.shape[0]):
        if species.of[slot] == sid:
            members[n] = slot
            n += 1
    parents = np.empty(1 if second < 0 else 2, dtype=np.int64)
    parents[0] = _ranked(members, fitness, first)
    if second >= 0:
        parents[1] = _ranked(members, fitness, second)
    return parents


@jit(inline=True)
def _ranked(members: Any, fitness: Any, rank: int) -> int:
    """The member (slots ascending) at `rank` by raw fitness, best first, ties to the lower
    slot (a stable sort of the members' −f: O(k log k), where counting each member's rivals
    was O(k²) and took milliseconds for a species of thousands)."""
    return members[np.argsort(-fitness[members], kind="mergesort")[rank]]


# -- what a kind of genome gives the loop -------------------------------------------------


@generic()
def breed(core: Any, parents: Any, slot: int) -> None:
    """The child of `parents` (one or two slots, their fitness in the store) in row `slot`:
    crossover or a copy, then mutation."""


@generic()
def has_room(core: Any, passes: int) -> bool:  # type: ignore[empty-body]
    """Whether one replacement, and `passes` schedule passes after it, surely fit the stores."""


@generic()
def run_schedule(core: Any) -> Any:
    """The kind's mutation schedule after a replacement (`schedule`); the slots it changed."""


@generic()
def genome_size(pop: Any, row: int) -> Any:
    """(nodes, enabled connections) of a genome, for metrics; (-1, -1) where it has none."""


@breed.register(Core)
@jit
def _breed_neat(core: Core, parents: Any, slot: int) -> None:
    """NEAT: crossover of two parents (blend of matching weights, thesis §4.2) or a copy of
    one, then the NEAT mutator (fig. 20)."""
    pop, params = core.pop, core.params
    if parents.shape[0] == 2:
        crossover_row(pop, parents[0], parents[1], slot, params.blend, params.recurrent)
    else:
        copy_row(pop, parents[0], pop, slot)
    mutate_row(pop, slot, core.registry, core.rng, core.mutation)
    sort_row(pop, slot)
    raise_bounds(core, slot)


@jit(inline=True)
def raise_bounds(core: Core, slot: int) -> None:
    """The row bounds cover the slot's genome, just changed."""
    bounds = core.bounds
    bounds.genes[0] = max(bounds.genes[0], core.pop.conn_count[slot])
    bounds.nodes[0] = max(bounds.nodes[0], core.pop.node_count[slot])


@jit
def measure_bounds(core: Core) -> None:
    """The row bounds exact: the most genes and nodes of any slot's genome now."""
    size = core.agents.fitness.shape[0]
    core.bounds.genes[0] = np.max(core.pop.conn_count[:size])
    core.bounds.nodes[0] = np.max(core.pop.node_count[:size])
    core.bounds.tick[0] = core.agents.ticks[0]


@jit(inline=True)
def _fits(core: Core, passes: int) -> bool:
    pop, size = core.pop, core.agents.fitness.shape[0]
    genes, nodes = core.bounds.genes[0], core.bounds.nodes[0]
    return (
        2 * genes + MAX_NEW_GENES * (1 + passes) + core.passes.model_size * genes
        <= pop.inn.shape[1]
        and 2 * nodes + MAX_NEW_NODES * (1 + passes) <= pop.node_id.shape[1]
        and core.registry.next_innovation[0] + MAX_NEW_GENES * (size + 1) < core.dense.shape[0]
        and core.species.next_id[0] + size < core.species.pos.shape[0]
    )


@has_room.register(Core)
@jit(inline=True)
def _neat_room(core: Core, passes: int) -> bool:
    """A child of any two slots (crossover's bound: the two parents' genes and nodes
    together), mutated once and by every schedule pass (at most `MAX_NEW_GENES` genes and
    `MAX_NEW_NODES` nodes each; an EDA mutation adds at most the model's genes, from
    `model_size` genomes), fits the rows; every slot's mutations fit `dense`; a
    re-speciation's founders fit the species' positions. The genomes' sizes are measured
    once a tick (`RowBounds`), and again before saying no."""
    if core.bounds.tick[0] != core.agents.ticks[0]:
        measure_bounds(core)
    if _fits(core, passes):
        return True
    measure_bounds(core)
    return _fits(core, passes)


@genome_size.register(GenomeStore)
@jit(inline=True)
def _neat_size(pop: GenomeStore, row: int) -> Any:
    return pop.node_count[row], np.count_nonzero(pop.enabled[row, : pop.conn_count[row]])


# -- the loop ---------------------------------------------------------------------------------


@jit(inline=True)
def tick_ages(core: Any) -> None:
    """A tick passes: every agent is one tick older."""
    agents = core.agents
    agents.ticks[0] += 1
    age = agents.age
    for i in range(age.shape[0]):
        age[i] += 1


@jit
def replace(core: Any) -> int:
    """One rtNEAT replacement (thesis §2.9 steps 1–6): the freed slot, now holding the unscored
    child (fitness 0, age 0), or -1 when no agent is old enough. Its choices come from the
    tick's species order, built once for all the tick's replacements (real time)."""
    return _replace(core, True)


@jit
def _replace(core: Any, ordered: bool) -> int:
    """`replace`, its choices from the tick's species order (`ordered`) or by passes over the
    slots (`worst_eligible_scan`...): the same answers."""
    pop, species, agents, params, rng = core.pop, core.species, core.agents, core.params, core.rng
    if ordered:
        slot = worst_eligible(agents, species, params)
    else:
        forget_order(species.order)  # none is kept: removals and children need not be noted
        slot = worst_eligible_scan(agents, species, params)
    if slot < 0:
        return -1
    fitness = agents.fitness
    remove(slot, species)
    if ordered:
        sid = parent_species(species, fitness, rng)
        parents = choose_parents(sid, species, fitness, params, rng)
    else:
        sid = parent_species_scan(species, fitness, rng)
        parents = choose_parents_scan(sid, species, fitness, params, rng)
    for p in parents:
        pop.fitness[p] = fitness[p]
    breed(core, parents, slot)
    pop.fitness[slot] = np.nan
    fitness[slot] = 0.0
    agents.age[slot] = 0
    assign(pop, slot, species, params, core.dense, 0)
    if params.min_lifetime <= 0:  # the child may be removed at once: the order lists it not
        forget_order(species.order)
    agents.reproductions[0] += 1
    done = agents.reproductions[0]
    if done % params.threshold_every == 0:
        adjust_threshold(species, params.target_species, params.threshold_floor,
                         params.threshold_step)  # fmt: skip
    if params.respeciate_every and done % params.respeciate_every == 0:
        respeciate(pop, species, params, core.dense, rng)
    return slot


@jit
def reproduce(core: Any) -> int:
    """Steady state (fitness known at birth, as in XOR): one tick is one replacement, its
    choices made by passes over the slots (a species order would be built for one use)."""
    tick_ages(core)
    return _replace(core, False)


@jit
def rank_by_adjusted_fitness(core: Core) -> Any:
    """Slots from the best to the worst f' (eq. 10), ties to the lower slot."""
    of, members, fitness = core.species.of, core.species.members, core.agents.fitness
    size = fitness.shape[0]
    adjusted = np.empty(size)
    for i in range(size):
        adjusted[i] = fitness[i] / members[of[i]]
    return np.argsort(-adjusted, kind="mergesort")


@run_schedule.register(Core)
@jit
def schedule(core: Core) -> Any:
    """The mutation schedule after a replacement (SPEC §5, thesis §5.1.2–5.1.5): rank by f'
    once, build the EDA model from the top when a pass is EDA, then each pass mutates the
    slots at its rank positions in rank order, skipping agents younger than m when
    `protect_young`, and an EDA pass's agents each with probability `eda_gate` (one draw of
    the schedule's Generator an agent, none at 1). The slots changed, in order (a slot twice
    if two passes changed it)."""
    passes, pop, rng, model, registry = (
        core.passes,
        core.pop,
        core.schedule_rng,
        core.model,
        core.registry,
    )
    age, m, recurrent = core.agents.age, core.params.min_lifetime, core.params.recurrent
    order = rank_by_adjusted_fitness(core)
    if np.any(passes.kind == EDA_PASS):
        if passes.model_reset:
            model_reset(model)
        for slot in order[: passes.model_size]:
            model_add(pop, slot, model)
    changed = []
    for p in range(MAX_PASSES):
        if passes.kind[p] == NO_PASS:
            continue
        for position in range(passes.start[p], passes.stop[p]):
            slot = order[position]
            if passes.protect_young and age[slot] < m:
                continue
            if passes.kind[p] == EDA_PASS:
                gate = passes.eda_gate[p]
                if gate < 1.0 and rng.random() >= gate:
                    continue  # gated: this agent is left alone this time (1: no draw at all)
                done = eda_mutate_row(pop, slot, model, passes.eda_power[p],
                                      passes.eda_structure[p], recurrent, rng)  # fmt: skip
            else:
                done = mutate_row(pop, slot, registry, rng, passes.mutation[p]) != 0
            if done:
                sort_row(pop, slot)
                raise_bounds(core, slot)
                changed.append(slot)
    return np.array(changed, dtype=np.int64)


@jit
def replace_due(core: Any, due: int, passes: int, replaced: Any) -> int:
    """Real time: the tick's `due` replacements (eq. 11), each tried once (a try with nobody old
    enough replaces no one, -1 in `replaced`); stops early, before a replacement that might not
    fit the stores. The count of tries done (the caller grows the core and calls for the rest)."""
    for k in range(due):
        if not has_room(core, passes):
            return k
        replaced[k] = replace(core)
    return due
