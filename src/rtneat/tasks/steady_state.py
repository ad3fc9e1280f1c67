"""Steady-state evolution, compiled: one evaluation per birth (thesis §5.1's XOR runs).

`evolve` replaces and scores in one call: each child is scored by the task (`score`, chosen by
the task's type: a truth table, the vector agents' circle...) as soon as it is born, then the
schedule's passes mutate and the mutated agents are scored again; the best genome so far is
kept in row |P| of the store, and a metrics row is appended every `metrics_every` births.
A task may ask the loop to stop between two replacements (`halted`): the Python tasks do.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rtneat.evolution.core import (
    genome_size,
    has_room,
    numpy_sum,
    reproduce,
    run_schedule,
)
from rtneat.evolution.speciation import copy_genome
from rtneat.jit import generic, jit
from rtneat.network.network import code_cyclic, row_code
from rtneat.structs import Struct, struct

# Why `evolve` returned.
DONE = 0  # the reproduction count reached `until`, or the best fitness reached `stop`
NO_BIRTH = 1  # a tick passed with nobody old enough to replace
NEED_ROOM = 2  # a replacement might not fit the rows: `state.grow` the core and call again
INVALID = 3  # a child could not be scored (wrong shape or cyclic: a bug upstream)


@generic(on=2)
def score(core: Any, slot: int, task: Any) -> bool:  # type: ignore[empty-body]
    """The task's fitness of the slot's genome, written to the agent's fitness (and the
    store's); False if the genome cannot be scored."""


@jit(inline=True)
def scored(core: Any, slot: int, value: float) -> bool:
    """What every `score` ends with: `value` becomes the slot's fitness (its agent's and its
    row's) when it is a number ≥ 0; False (the genome cannot be scored) when not, NaN too."""
    if not value >= 0.0:
        return False
    core.agents.fitness[slot] = value
    core.pop.fitness[slot] = value
    return True


@generic()
def halted(task: Any) -> bool:  # type: ignore[empty-body]
    """Whether the task asks the loop to stop after the replacement in progress (a Python
    task that is solved, or a Ctrl-C it saw during the evaluation); never for the built-in
    tasks."""


@struct
class MetricsLog(Struct):
    """Metrics rows as `evolve` appends them (the runner's `METRICS_FIELDS`), `count[0]` so
    far; each column has room for every row of the call."""

    reproduction: np.ndarray
    best_fitness: np.ndarray
    mean_fitness: np.ndarray
    species: np.ndarray
    threshold: np.ndarray
    best_nodes: np.ndarray
    best_connections: np.ndarray
    count: np.ndarray


def new_metrics_log(rows: int) -> MetricsLog:
    ints = [np.zeros(rows, dtype=np.int64) for _ in range(4)]
    floats = [np.zeros(rows) for _ in range(3)]
    return MetricsLog(
        ints[0], floats[0], floats[1], ints[1], floats[2], ints[2], ints[3],
        np.zeros(1, dtype=np.int64),
    )  # fmt: skip


def metrics_rows(log: MetricsLog) -> list[dict[str, Any]]:
    """The rows written, as the runner keeps them: counts as ints, the rest floats; a genome
    size the kind has not (-1) as an empty field."""
    n = int(log.count[0])
    columns = {name: getattr(log, name)[:n].tolist() for name in MetricsLog._fields[:-1]}
    for name in ("best_nodes", "best_connections"):
        columns[name] = ["" if v < 0 else v for v in columns[name]]
    return [dict(zip(columns, row, strict=True)) for row in zip(*columns.values(), strict=True)]


@jit(inline=True)
def track_best(core: Any, slot: int, best: np.ndarray) -> None:
    """A copy of the slot's genome in row |P| when it beats the best so far (`best[0]`)."""
    fitness = core.agents.fitness
    if fitness[slot] > best[0]:
        best[0] = fitness[slot]
        copy_genome(core.pop, slot, core.pop, fitness.shape[0])


@jit
def record(core: Any, log: MetricsLog) -> None:
    """A metrics row of the population as it is: the best agent now, the mean, species, δt."""
    fitness = core.agents.fitness
    best = np.argmax(fitness)
    k = log.count[0]
    log.reproduction[k] = core.agents.reproductions[0]
    log.best_fitness[k] = fitness[best]
    log.mean_fitness[k] = numpy_sum(fitness) / fitness.shape[0]  # np.mean
    log.species[k] = core.species.count[0]
    log.threshold[k] = core.species.threshold[0]
    nodes, connections = genome_size(core.pop, best)
    log.best_nodes[k] = nodes
    log.best_connections[k] = connections
    log.count[0] = k + 1


@jit
def evolve(core: Any, task: Any, best: np.ndarray, until: int, stop: float,
           metrics_every: int, log: MetricsLog, passes: int) -> int:  # fmt: skip
    """Replace and score until `until` reproductions or a best fitness ≥ `stop` (or a reason
    to stop early, see the codes), the schedule's `passes` mutating and the mutated agents
    scored again after each replacement."""
    while _going(core, task, best, until, stop):
        status = _replace_and_score(core, task, best, passes)
        if status != DONE:
            return status
        if passes and not scheduled_and_scored(core, task, best):
            return INVALID
        if core.agents.reproductions[0] % metrics_every == 0:
            record(core, log)
    return DONE


@jit(inline=True)
def scheduled_and_scored(core: Any, task: Any, best: np.ndarray) -> bool:
    """The schedule's passes once, each agent they changed scored again (once, however many
    passes changed it) and the best kept; False if one cannot be scored."""
    changed = run_schedule(core)
    scored = np.zeros(core.agents.fitness.shape[0], dtype=np.bool_)
    for s in changed:
        if not scored[s]:
            scored[s] = True
            if not score(core, s, task):
                return False
    for s in changed:
        track_best(core, s, best)
    return True


@jit
def evolve_unscheduled(core: Any, task: Any, best: np.ndarray, until: int, stop: float,
                       metrics_every: int, log: MetricsLog) -> int:  # fmt: skip
    """`evolve` for a schedule of no passes: the schedule's code (ranking, the EDA model) is
    never compiled for such a run (about a sixth of a cold compile)."""
    while _going(core, task, best, until, stop):
        status = _replace_and_score(core, task, best, 0)
        if status != DONE:
            return status
        if core.agents.reproductions[0] % metrics_every == 0:
            record(core, log)
    return DONE


@jit(inline=True)
def _going(core: Any, task: Any, best: np.ndarray, until: int, stop: float) -> bool:
    return core.agents.reproductions[0] < until and not best[0] >= stop and not halted(task)


@jit(inline=True)
def _replace_and_score(core: Any, task: Any, best: np.ndarray, passes: int) -> int:
    """One replacement, its child scored and the best kept: DONE, or why it could not be."""
    if not has_room(core, passes):
        return NEED_ROOM
    slot = reproduce(core)
    if slot < 0:
        return NO_BIRTH
    if not score(core, slot, task):
        return INVALID
    track_best(core, slot, best)
    return DONE


# -- a steady loop driven from Python (`tasks.batch_loop`: fitness computed in Python) -----


@jit
def breed_children(core: Any, passes: int, slots: np.ndarray) -> Any:
    """Up to `len(slots)` reproductions in a row, each child unscored (fitness 0, age 0) in the
    freed slot it takes, in `slots`: (the count bred, DONE), or fewer and why (NEED_ROOM:
    grow the core and call again for the rest; NO_BIRTH: nobody was old enough)."""
    for j in range(slots.shape[0]):
        if not has_room(core, passes):
            return j, NEED_ROOM
        slot = reproduce(core)
        if slot < 0:
            return j, NO_BIRTH
        slots[j] = slot
    return slots.shape[0], DONE


@jit
def scheduled(core: Any, passes: int) -> Any:
    """The schedule's passes once (see `evolve`): the slots they changed, in order, or None
    when the passes might not fit the stores (grow the core and call again)."""
    if not has_room(core, passes):
        return None
    return run_schedule(core)


@jit
def keep_best(core: Any, slot: int) -> None:
    """A copy of the slot's genome in row |P|, the best genome so far."""
    copy_genome(core.pop, slot, core.pop, core.agents.fitness.shape[0])


@jit
def slot_code(core: Any, slot: int) -> Any:
    """The slot's network as two flat arrays, and whether it is a cyclic feed-forward genome
    (one the core should never breed)."""
    ints, floats = row_code(core.pop, slot, core.params.recurrent)
    return ints, floats, code_cyclic(ints)


@jit
def score_all(core: Any, task: Any, best: np.ndarray) -> int:
    """Every slot scored in slot order and the best tracked (a run's initial population); -1,
    or the first slot that cannot be scored."""
    for slot in range(core.agents.fitness.shape[0]):
        if not score(core, slot, task):
            return slot
        track_best(core, slot, best)
    return -1
