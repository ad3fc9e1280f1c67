"""Speciation with a dynamic threshold (thesis §2.8, fig. 11; eq. 9), compiled.

Genome-agnostic: a kind of genome (its store type) gives `copy_genome` and the distance
(`prepare_rep`, `rep_distance`, `release_rep`); NEAT genomes (`GenomeStore`) register eq. 9
here, the thesis's vector agents their Euclidean distance in `evolution.vector_agents`.

Species live in positions 0..count-1, in the order they were founded (extinct ones removed, the
rest keeping their order): species at position k has id `ids[k]` and its representative, a
snapshot genome rather than a live agent, in row k of `reps`; `pos[id]` is its position (-1:
extinct); `of[slot]` the id of each slot's species (-1 while a slot is being replaced);
`members[id]` its member count. `order` keeps each species' members in order through a tick
(`evolution.species_order`), so replacements need no pass over the population.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rtneat.evolution.species_order import (
    SpeciesOrder,
    forget_order,
    note_added,
    note_removed,
)
from rtneat.genome.distance import clear_weights, dense_distance, scatter_weights
from rtneat.genome.store import GenomeStore, copy_row
from rtneat.jit import generic, jit
from rtneat.structs import Struct, struct


@struct
class SpeciesState(Struct):
    """The species of a population (see the module's docstring); `count[0]` alive,
    `next_id[0]` the next id to found, `threshold[0]` δt."""

    reps: Any
    ids: np.ndarray
    pos: np.ndarray
    of: np.ndarray
    count: np.ndarray
    next_id: np.ndarray
    threshold: np.ndarray
    members: np.ndarray
    order: SpeciesOrder


@generic()
def copy_genome(source: Any, row: int, target: Any, to: int) -> None:
    """Row `to` of store `target` becomes a copy of row `row` of `source` (fitness included)."""


@generic()
def prepare_rep(reps: Any, k: int, dense: Any) -> None:
    """Get representative k ready for `rep_distance` (NEAT: scatter its weights into `dense`)."""


@generic()
def release_rep(reps: Any, k: int, dense: Any) -> None:
    """Undo `prepare_rep`."""


@generic()
def rep_distance(pop: Any, slot: int, reps: Any, k: int, dense: Any, params: Any) -> float:  # type: ignore[empty-body]
    """The compatibility distance between the slot's genome and the prepared representative."""


copy_genome.register(GenomeStore)(copy_row)


@prepare_rep.register(GenomeStore)
@jit(inline=True)
def _scatter(reps: GenomeStore, k: int, dense: Any) -> None:
    scatter_weights(reps, k, dense)


@release_rep.register(GenomeStore)
@jit(inline=True)
def _clear(reps: GenomeStore, k: int, dense: Any) -> None:
    clear_weights(reps, k, dense)


@rep_distance.register(GenomeStore)
@jit(inline=True)
def _eq9(pop: GenomeStore, slot: int, reps: GenomeStore, k: int, dense: Any, params: Any) -> float:
    """δ of eq. 9, the representative's weights scattered in `dense`."""
    return dense_distance(pop, slot, reps, k, dense, params.c1, params.c2, params.c3)


@jit
def _drop(species: SpeciesState, k: int) -> None:
    """Species at position k goes extinct; the later ones move up, keeping their order."""
    count = species.count[0]
    species.pos[species.ids[k]] = -1
    for j in range(k, count - 1):
        species.ids[j] = species.ids[j + 1]
        species.pos[species.ids[j]] = j
        copy_genome(species.reps, j + 1, species.reps, j)
    species.count[0] = count - 1


@jit
def _found(pop: Any, slot: int, species: SpeciesState) -> int:
    """A new species, last in order, represented by a copy of the slot's genome; its position."""
    k = species.count[0]
    new_id = species.next_id[0]
    copy_genome(pop, slot, species.reps, k)
    species.ids[k] = new_id
    species.pos[new_id] = k
    species.members[new_id] = 0
    species.next_id[0] = new_id + 1
    species.count[0] = k + 1
    return k


@jit
def assign(pop: Any, slot: int, species: SpeciesState, params: Any, dense: Any,
           start: int) -> int:  # fmt: skip
    """The genome loop for one genome: the first species (from position `start`) whose
    representative lies within δt, else a new species; its id."""
    label = -1
    reps, threshold = species.reps, species.threshold[0]
    for k in range(start, species.count[0]):
        prepare_rep(reps, k, dense)
        d = rep_distance(pop, slot, reps, k, dense, params)
        release_rep(reps, k, dense)
        if d < threshold:
            label = k
            break
    if label < 0:
        label = _found(pop, slot, species)
    species.of[slot] = species.ids[label]
    species.members[species.ids[label]] += 1
    note_added(species.order, slot)
    return species.of[slot]


@jit
def remove(slot: int, species: SpeciesState) -> None:
    """The slot leaves its species; a species left empty goes extinct."""
    sid = species.of[slot]
    if sid < 0:
        return
    species.of[slot] = -1
    species.members[sid] -= 1
    note_removed(species.order, slot, sid)
    if species.members[sid] == 0:
        _drop(species, species.pos[sid])


@jit
def adjust_threshold(species: SpeciesState, target: float, floor: float, step: float) -> None:
    """δt one step toward the target species count: lower when too few, never below the floor;
    higher when too many."""
    count = species.count[0]
    if count < target:
        species.threshold[0] = max(floor, species.threshold[0] - step)
    elif count > target:
        species.threshold[0] += step


@jit
def respeciate(pop: Any, species: SpeciesState, params: Any, dense: Any,
               rng: Any) -> None:  # fmt: skip
    """Whole-population re-speciation: every slot against the representatives (founders
    appended), empty species dropped, then each species' representative drawn among its
    members.

    The genome loop runs representative by representative (each scattered once): a genome
    takes the first species within δt either way, and founders come after every old species.
    """
    of, reps, ids, members = species.of, species.reps, species.ids, species.members
    size = of.shape[0]
    of[:] = -1
    forget_order(species.order)
    existing = species.count[0]
    threshold = species.threshold[0]
    for k in range(existing):
        members[ids[k]] = 0
    for k in range(existing):
        prepare_rep(reps, k, dense)
        for slot in range(size):
            if of[slot] < 0 and rep_distance(pop, slot, reps, k, dense, params) < threshold:
                of[slot] = ids[k]
                members[ids[k]] += 1
        release_rep(reps, k, dense)
    for slot in range(size):
        if of[slot] < 0:
            assign(pop, slot, species, params, dense, existing)
    k = 0
    while k < species.count[0]:
        if k < existing and members[species.ids[k]] == 0:
            _drop(species, k)
            existing -= 1
        else:
            k += 1
    for k in range(species.count[0]):  # a representative drawn from the species' slots
        copy_genome(pop, _nth_member(of, species.ids[k], rng), species.reps, k)


@jit(inline=True)
def _nth_member(of: Any, sid: int, rng: Any) -> int:
    """A slot of species `sid` drawn uniformly: the drawn index among its slots in slot order
    (as `np.flatnonzero(of == sid)[rng.integers(0, n)]`, without the array)."""
    n = 0
    for slot in range(of.shape[0]):
        if of[slot] == sid:
            n += 1
    drawn = rng.integers(0, n)
    for slot in range(of.shape[0]):
        if of[slot] == sid:
            if drawn == 0:
                return slot
            drawn -= 1
    return -1
