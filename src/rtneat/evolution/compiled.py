"""The rtNEAT replacement compiled end to end (numba), over genomes held as `GenomeRows`.

`replace` is `RtNeat.replace` for NEAT genomes with the NEAT mutator, feed-forward, step by step:
the same random draws in the same order and the same floating-point operations, so a run gives
the same bits on either path (tests compare whole runs). `CompiledLoop` holds the state, loads it
from an `RtNeat` loop and writes it back, so a run can change path between any two replacements.

State, as compiled code sees it (all arrays, changed in place):
- `pop`: the population store (`GenomeRows.arrays()`), slot i in row i, row |P| spare (the best
  genome of a run); `reps`: the species representatives, species k (in `Speciation.species`
  order) in row k; `species_ids[k]` its id, `species_pos[id]` its k (-1: extinct);
- `species_of`, `fitness`, `age`: as `RtNeat`'s; `ints` = (ticks, reproductions, next species id,
  species count); `floats` = (δt, best fitness so far); `params`: `loop_params`;
- the registry as `mutation.kernels` keeps it; `dense`, NaN but while a representative's weights
  are scattered into it for eq. 9 (one entry per innovation); the mutation parameters; the
  Generator.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from rtneat.config import MutationConfig
from rtneat.evolution.rtneat import SORT_BELOW, RtNeat
from rtneat.evolution.schedules import Schedule
from rtneat.evolution.species import Species
from rtneat.genome.genome import Genome
from rtneat.genome.innovation import InnovationRegistry
from rtneat.genome.row_kernels import (
    clear_weights,
    copy_row,
    crossover_row,
    dense_distance,
    scatter_weights,
    sort_row,
)
from rtneat.genome.rows import ACTIVATION_CODES, FITNESS, GenomeRows
from rtneat.jit import njit
from rtneat.mutation.eda import EDAModel, EDAMutator
from rtneat.mutation.eda_kernels import (
    eda_mutate_row,
    grow_model,
    model_add,
    model_arrays,
    model_from_arrays,
    model_reset,
)
from rtneat.mutation.kernels import (
    PARAM_COUNT,
    mutate_row,
    mutation_params,
    registry_from_typed,
    registry_to_typed,
)
from rtneat.mutation.neat import NEATMutator

TICKS, REPRODUCTIONS, NEXT_ID, SPECIES = 0, 1, 2, 3
THRESHOLD, BEST = 0, 1
# `params`, in this order
(
    MIN_LIFETIME,
    SURVIVAL,
    CROSSOVER,
    C1,
    C2,
    C3,
    FLOOR,
    STEP,
    TARGET,
    THRESHOLD_EVERY,
    RESPECIATE_EVERY,
    BLEND,
    PROTECT_YOUNG,
    MODEL_SIZE,
    MODEL_RESET,
) = range(15)


def loop_params(loop: RtNeat[Any], blend: float, schedule: Schedule | None) -> np.ndarray:
    """The constants of `loop`, crossover's blend factor and the schedule's, as compiled code
    reads them."""
    s, p = loop.speciation.config, loop.population
    protect = schedule is not None and schedule.protect_young
    model_size = 0 if schedule is None or schedule.eda is None else schedule.model_size(loop.size)
    reset = schedule is None or schedule.model_reset
    return np.array(
        [
            loop.min_lifetime,
            p.survival_threshold,
            p.crossover_prob,
            s.c1,
            s.c2,
            s.c3,
            s.threshold_floor,
            s.threshold_step,
            loop.speciation.target_species,
            loop.threshold_every,
            loop.respeciate_every,
            blend,
            protect,
            model_size,
            reset,
        ],
        dtype=np.float64,
    )


@njit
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


@njit
def _members(species_of: Any, sid: int) -> Any:
    """The species' slots, ascending."""
    return np.flatnonzero(species_of == sid)


@njit
def _drop_species(reps: Any, species_ids: Any, species_pos: Any, ints: Any, k: int) -> None:
    """Species at position k goes extinct; the later ones move up, keeping their order."""
    count = ints[SPECIES]
    species_pos[species_ids[k]] = -1
    for j in range(k, count - 1):
        species_ids[j] = species_ids[j + 1]
        species_pos[species_ids[j]] = j
        copy_row(reps, j + 1, reps, j)
    ints[SPECIES] = count - 1


@njit
def _found(pop: Any, slot: int, reps: Any, species_ids: Any, species_pos: Any, ints: Any) -> int:
    """A new species, last in order, represented by a copy of the slot's genome."""
    k = ints[SPECIES]
    copy_row(pop, slot, reps, k)
    species_ids[k] = ints[NEXT_ID]
    species_pos[ints[NEXT_ID]] = k
    ints[NEXT_ID] += 1
    ints[SPECIES] = k + 1
    return k


@njit
def _within(pop: Any, slot: int, reps: Any, k: int, dense: Any, floats: Any, params: Any) -> bool:
    """Whether the slot's genome lies within δt of species k's representative."""
    scatter_weights(reps, k, dense)
    d = dense_distance(pop, slot, reps, k, dense, params[C1], params[C2], params[C3])
    clear_weights(reps, k, dense)
    return d < floats[THRESHOLD]


@njit
def assign(pop: Any, slot: int, reps: Any, species_ids: Any, species_pos: Any, species_of: Any,
           ints: Any, floats: Any, params: Any, dense: Any, start: int = 0) -> int:  # fmt: skip
    """`Speciation.assign`: the first species (from position `start`) within δt, else a new
    one; its id."""
    label = -1
    for k in range(start, ints[SPECIES]):
        if _within(pop, slot, reps, k, dense, floats, params):
            label = k
            break
    if label < 0:
        label = _found(pop, slot, reps, species_ids, species_pos, ints)
    species_of[slot] = species_ids[label]
    return species_of[slot]


@njit
def remove(slot: int, reps: Any, species_ids: Any, species_pos: Any, species_of: Any,
           ints: Any) -> None:  # fmt: skip
    """`Speciation.remove`: the slot leaves its species; a species left empty goes extinct."""
    sid = species_of[slot]
    if sid < 0:
        return
    species_of[slot] = -1
    if not np.any(species_of == sid):
        _drop_species(reps, species_ids, species_pos, ints, species_pos[sid])


@njit
def respeciate(pop: Any, reps: Any, species_ids: Any, species_pos: Any, species_of: Any,
               ints: Any, floats: Any, params: Any, dense: Any, rng: Any) -> None:  # fmt: skip
    """`Speciation.respeciate`: every slot against the representatives (founders appended),
    empty species dropped, then each species' representative drawn among its members.

    The genome loop runs representative by representative (each scattered once): a genome
    takes the first species within δt either way, and founders come after every old species.
    """
    size = species_of.shape[0]
    species_of[:] = -1
    existing = ints[SPECIES]
    for k in range(existing):
        scatter_weights(reps, k, dense)
        for slot in range(size):
            if species_of[slot] < 0:
                d = dense_distance(pop, slot, reps, k, dense, params[C1], params[C2], params[C3])
                if d < floats[THRESHOLD]:
                    species_of[slot] = species_ids[k]
        clear_weights(reps, k, dense)
    for slot in range(size):
        if species_of[slot] < 0:
            assign(pop, slot, reps, species_ids, species_pos, species_of, ints, floats, params,
                   dense, existing)  # fmt: skip
    k = 0
    while k < ints[SPECIES]:
        if k < existing and not np.any(species_of == species_ids[k]):
            _drop_species(reps, species_ids, species_pos, ints, k)
            existing -= 1
        else:
            k += 1
    for k in range(ints[SPECIES]):
        members = _members(species_of, species_ids[k])
        copy_row(pop, members[rng.integers(0, members.shape[0])], reps, k)


@njit
def _parent_species(species_ids: Any, species_pos: Any, species_of: Any, fitness: Any,
                    ints: Any, rng: Any) -> int:  # fmt: skip
    """Roulette over species by mean raw fitness (eq. 12), as `RtNeat._choose_parent_species`:
    each species' fitness summed in slot order, over its size."""
    count = ints[SPECIES]
    sums = np.zeros(count)
    sizes = np.zeros(count, dtype=np.int64)
    for slot in range(species_of.shape[0]):
        if species_of[slot] >= 0:
            k = species_pos[species_of[slot]]
            sums[k] += fitness[slot]
            sizes[k] += 1
    means = sums / sizes
    total = numpy_sum(means)
    if not total > 0:
        return species_ids[rng.integers(0, count)]
    cdf = np.empty(count)
    running = 0.0
    for k in range(count):
        running = means[k] / total if k == 0 else running + means[k] / total
        cdf[k] = running
    u = rng.random()
    index = 0
    for k in range(count):  # bisect_right over cdf / last
        if cdf[k] / running <= u:
            index = k + 1
    return species_ids[index]


@njit
def _parents(sid: int, species_of: Any, fitness: Any, params: Any, rng: Any) -> Any:
    """One or two parents from the species' top fraction by raw fitness (`_choose_parents`):
    the members sorted best first, ties by slot, at the ranks drawn."""
    members = _members(species_of, sid)
    keep = max(1, math.ceil(params[SURVIVAL] * members.shape[0]))
    i = rng.integers(0, keep)
    ranks = [i]
    if keep >= 2 and rng.random() < params[CROSSOVER]:
        j = rng.integers(0, keep - 1)
        ranks.append(j if j < i else j + 1)
    keys = -fitness[members]
    parents = np.empty(len(ranks), dtype=np.int64)
    if members.shape[0] < SORT_BELOW:
        pool = members[np.argsort(keys, kind="mergesort")]
        for n, r in enumerate(ranks):
            parents[n] = pool[r]
        return parents
    part = np.partition(keys, np.array(ranks))  # `rtneat.ranked_slots`: each rank's value,
    for n, r in enumerate(ranks):  # then the rank among that value's ties, in slot order
        value = part[r]
        before = np.count_nonzero(keys < value)
        parents[n] = members[np.flatnonzero(keys == value)[r - before]]
    return parents


@njit
def replace(pop: Any, reps: Any, species_ids: Any, species_pos: Any, species_of: Any,
            fitness: Any, age: Any, ints: Any, floats: Any, params: Any, connections: Any,
            splits: Any, counters: Any, dense: Any, mutation: Any, rng: Any) -> int:  # fmt: skip
    """One tick of `RtNeat.reproduce`: the freed slot, now holding the unscored child, or -1."""
    ints[TICKS] += 1
    size = species_of.shape[0]
    sizes = np.zeros(ints[SPECIES] + 1, dtype=np.int64)  # the last counts unassigned slots
    where = np.empty(size, dtype=np.int64)
    for i in range(size):
        age[i] += 1
        where[i] = ints[SPECIES] if species_of[i] < 0 else species_pos[species_of[i]]
        sizes[where[i]] += 1
    best, slot = np.inf, -1
    for i in range(size):  # step 2: the first of the lowest adjusted fitness f / |species|
        if age[i] >= params[MIN_LIFETIME]:  # eligible
            adjusted = fitness[i] / sizes[where[i]]
            if adjusted < best or slot < 0:
                best, slot = adjusted, i
    if slot < 0:
        return -1
    remove(slot, reps, species_ids, species_pos, species_of, ints)
    sid = _parent_species(species_ids, species_pos, species_of, fitness, ints, rng)
    parents = _parents(sid, species_of, fitness, params, rng)
    for p in parents:
        pop.fitness[p] = fitness[p]
    if parents.shape[0] == 2:
        crossover_row(pop, parents[0], parents[1], slot, params[BLEND])
    else:
        copy_row(pop, parents[0], pop, slot)
    mutate_row(*pop[:FITNESS], slot, connections, splits, counters, rng, mutation)
    sort_row(pop, slot)
    pop.fitness[slot] = np.nan
    fitness[slot] = 0.0
    age[slot] = 0
    assign(pop, slot, reps, species_ids, species_pos, species_of, ints, floats, params, dense)
    ints[REPRODUCTIONS] += 1
    if ints[REPRODUCTIONS] % int(params[THRESHOLD_EVERY]) == 0:
        count, target = ints[SPECIES], params[TARGET]
        if count < target:
            floats[THRESHOLD] = max(params[FLOOR], floats[THRESHOLD] - params[STEP])
        elif count > target:
            floats[THRESHOLD] += params[STEP]
    every = int(params[RESPECIATE_EVERY])
    if every and ints[REPRODUCTIONS] % every == 0:
        respeciate(pop, reps, species_ids, species_pos, species_of, ints, floats, params, dense,
                   rng)  # fmt: skip
    return slot


@njit
def schedule(pop: Any, species_pos: Any, species_of: Any, fitness: Any, age: Any, params: Any,
             bounds: Any, pass_kind: Any, pass_params: Any, model: Any, connections: Any,
             splits: Any, counters: Any, rng: Any) -> Any:  # fmt: skip
    """`Schedule.__call__`: rank by f' once (best first, ties to the lower slot), build the EDA
    model from the top when there is an EDA pass, then each pass mutates the slots at its rank
    positions `bounds[p]` in rank order, skipping young ones when protected. The slots changed,
    in order (a slot twice if two passes changed it)."""
    size = species_of.shape[0]
    sizes = np.zeros(species_pos.shape[0], dtype=np.int64)
    for i in range(size):
        sizes[species_pos[species_of[i]]] += 1
    adjusted = np.empty(size)
    for i in range(size):
        adjusted[i] = fitness[i] / sizes[species_pos[species_of[i]]]
    order = np.argsort(-adjusted, kind="mergesort")
    if np.any(pass_kind == EDA_PASS):
        if params[MODEL_RESET]:
            model_reset(model)
        for slot in order[: int(params[MODEL_SIZE])]:
            model_add(pop, slot, model)
    changed = []
    for p in range(bounds.shape[0]):
        for position in range(bounds[p, 0], bounds[p, 1]):
            slot = order[position]
            if params[PROTECT_YOUNG] and age[slot] < params[MIN_LIFETIME]:
                continue
            if pass_kind[p] == EDA_PASS:
                done = eda_mutate_row(pop, slot, model, pass_params[p, EDA_POWER],
                                      pass_params[p, EDA_STRUCTURE] != 0.0, rng)  # fmt: skip
            else:
                done = mutate_row(*pop[:FITNESS], slot, connections, splits, counters, rng,
                                  pass_params[p]) != 0  # fmt: skip
            if done:
                sort_row(pop, slot)
                changed.append(slot)
    return np.array(changed, dtype=np.int64)


NEAT_PASS, EDA_PASS = 0, 1
EDA_POWER, EDA_STRUCTURE = 0, 1  # an EDA pass's `pass_params` row


def schedule_arrays(
    schedule: Schedule | None, size: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A schedule's passes as `schedule` takes them: rank bounds, kinds and mutator params."""
    passes = [] if schedule is None else list(schedule.passes)
    bounds = np.zeros((len(passes), 2), dtype=np.int64)
    kinds = np.zeros(len(passes), dtype=np.int64)
    params = np.zeros((len(passes), PARAM_COUNT))
    for k, p in enumerate(passes):
        positions = p.positions(size)
        bounds[k] = positions.start, positions.stop
        m = p.mutator
        if isinstance(m, EDAMutator):
            kinds[k] = EDA_PASS
            params[k, EDA_POWER], params[k, EDA_STRUCTURE] = m.power, m.structure
        else:
            assert isinstance(m, NEATMutator), f"no compiled twin of {type(m).__name__}"
            params[k] = mutation_params(m.params, ACTIVATION_CODES[m.hidden_activation],
                                        m.hidden_response)  # fmt: skip
    return bounds, kinds, params


class LoopState(NamedTuple):
    """`replace`'s arguments, in order (see the module's docstring)."""

    pop: tuple[np.ndarray, ...]
    reps: tuple[np.ndarray, ...]
    species_ids: np.ndarray
    species_pos: np.ndarray
    species_of: np.ndarray
    fitness: np.ndarray
    age: np.ndarray
    ints: np.ndarray
    floats: np.ndarray
    params: np.ndarray
    connections: Any
    splits: Any
    counters: np.ndarray
    dense: np.ndarray
    mutation: np.ndarray
    rng: np.random.Generator
    bounds: np.ndarray
    pass_kind: np.ndarray
    pass_params: np.ndarray
    model: tuple[np.ndarray, ...]
    schedule_rng: np.random.Generator


class CompiledLoop:
    """An `RtNeat` loop's state as compiled code holds it, loaded from and stored back to it.

    `fitness`, `age` and `species_of` are the loop's own arrays (shared, never copied); the
    genomes, species and registry are converted. `state()` is the argument tuple compiled loops
    take. After `store()`, the loop and registry are exactly as the Python path leaves them.
    """

    def __init__(
        self,
        loop: RtNeat[Any],
        registry: InnovationRegistry,
        mutation: MutationConfig,
        hidden_activation: str,
        hidden_response: float,
        best: Genome | None,
        best_fitness: float,
        schedule: Schedule | None,
        schedule_rng: np.random.Generator,
    ) -> None:
        self.loop = loop
        self.registry = registry
        size = loop.size
        self.schedule = schedule
        self.params = loop_params(loop, mutation.weight_blend_factor, schedule)
        self.bounds, self.pass_kind, self.pass_params = schedule_arrays(schedule, size)
        self.schedule_rng = schedule_rng
        self.mutation = mutation_params(
            mutation, ACTIVATION_CODES[hidden_activation], hidden_response
        )
        self.pop = GenomeRows(size + 1)
        self.reps = GenomeRows(2 * size + 2)
        self.species_ids = np.zeros(2 * size + 2, dtype=np.int64)
        for slot, genome in enumerate(loop.genomes):
            self.pop.put(slot, genome)
        if best is not None:
            self.pop.put(size, best)
        species = list(loop.speciation.species.values())
        for k, s in enumerate(species):
            self.reps.put(k, s.representative)
            self.species_ids[k] = s.id
        self.species_pos = np.full(2 * (loop.speciation.next_id + size) + 2, -1, dtype=np.int64)
        self.species_pos[self.species_ids[: len(species)]] = np.arange(len(species))
        self.widen(0, 0)
        self.ints = np.array(
            [loop.ticks, loop.reproductions, loop.speciation.next_id, len(species)],
            dtype=np.int64,
        )
        self.floats = np.array([loop.speciation.threshold, best_fitness], dtype=np.float64)
        self.connections, self.splits, self.counters = registry_to_typed(registry)
        self.dense = np.full(max(64, 2 * registry.next_innovation), np.nan)
        eda = None if schedule is None else schedule.eda
        self.model = model_arrays(EDAModel() if eda is None else eda.model, self.dense.shape[0])

    @property
    def reproductions(self) -> int:
        return int(self.ints[REPRODUCTIONS])

    @property
    def best_fitness(self) -> float:
        return float(self.floats[BEST])

    def widen(self, genes: int, nodes: int) -> None:
        """Room for `genes` genes and `nodes` nodes per row, in both stores alike."""
        for store in (self.pop, self.reps):
            store.reserve(max(genes, self.pop.gene_capacity, self.reps.gene_capacity),
                          max(nodes, self.pop.node_capacity, self.reps.node_capacity))  # fmt: skip

    def grow(self) -> None:
        """Room for any child of the current population, and for the schedule's mutations of
        it and of the others (compiled code asked for it, see `tasks.compiled._room`)."""
        size = self.loop.size
        if self.counters[1] + 3 * (size + 1) >= self.dense.shape[0]:  # a replacement's new ones
            self.dense = np.full(2 * (self.counters[1] + 3 * (size + 1)), np.nan)
            self.model = grow_model(self.model, self.dense.shape[0])
        if self.ints[NEXT_ID] + size >= self.species_pos.shape[0]:  # ids to found
            grown = np.full(2 * (self.ints[NEXT_ID] + size), -1, dtype=np.int64)
            grown[: self.species_pos.shape[0]] = self.species_pos
            self.species_pos = grown
        genes = int(self.pop.conn_count[:size].max())
        nodes = int(self.pop.node_count[:size].max())
        passes = self.bounds.shape[0]
        room = 2 * genes + 3 * (1 + passes) + int(self.params[MODEL_SIZE]) * genes
        self.widen(2 * room, 2 * (2 * nodes + 1 + passes))

    def state(self) -> LoopState:
        loop = self.loop
        return LoopState(
            self.pop.arrays(),
            self.reps.arrays(),
            self.species_ids,
            self.species_pos,
            loop.speciation.species_of,
            loop.fitness,
            loop.age,
            self.ints,
            self.floats,
            self.params,
            self.connections,
            self.splits,
            self.counters,
            self.dense,
            self.mutation,
            loop.rng,
            self.bounds,
            self.pass_kind,
            self.pass_params,
            self.model,
            self.schedule_rng,
        )

    def best(self) -> Genome:
        return self.pop.get(self.loop.size)

    def store(self) -> None:
        """Write the state back into the loop and the registry (in place)."""
        loop = self.loop
        loop.genomes = [self.pop.get(slot) for slot in range(loop.size)]
        loop.ticks, loop.reproductions = int(self.ints[TICKS]), self.reproductions
        speciation = loop.speciation
        speciation.threshold = float(self.floats[THRESHOLD])
        speciation.next_id = int(self.ints[NEXT_ID])
        speciation.species = {}
        for k in range(int(self.ints[SPECIES])):
            sid = int(self.species_ids[k])
            members = set(np.flatnonzero(speciation.species_of == sid).tolist())
            speciation.species[sid] = Species(sid, self.reps.get(k), members)
        restored = registry_from_typed(self.connections, self.splits, self.counters)
        self.registry.__dict__.update(restored.__dict__)
        if self.schedule is not None and self.schedule.eda is not None:
            self.schedule.eda.model = model_from_arrays(self.model)
