"""Generational evolution of a scored task, compiled: a generation is evaluated as one batch.

`evolve_generations` breeds a whole generation (`evolution.generation.next_generation`), scores
every slot with the task's `score`, runs the schedule's passes once (ranked by f', as after a
replacement in steady state: SPEC §5) and scores the mutated agents again, keeps the best genome
in row |P| and appends one metrics row a generation. It makes whole generations only, while one
more fits within `until` reproductions.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rtneat.evolution.core import has_room
from rtneat.evolution.generation import Lineage, next_generation
from rtneat.jit import jit
from rtneat.tasks.steady_state import (
    DONE,
    INVALID,
    NEED_ROOM,
    MetricsLog,
    halted,
    record,
    scheduled_and_scored,
    score,
    track_best,
)


@jit
def evolve_generations(core: Any, lineage: Lineage, task: Any, best: np.ndarray, until: int,
                       stop: float, log: MetricsLog, passes: int) -> int:  # fmt: skip
    """Generations until the next would pass `until` reproductions, or a best fitness ≥ `stop`,
    or the task halts; DONE, NEED_ROOM (grow the stores and call again: a generation's
    schedule still due runs first) or INVALID."""
    while True:
        if lineage.pending[0]:
            if not has_room(core, passes):
                return NEED_ROOM
            status = _scheduled(core, lineage, task, best)
            if status != DONE:
                return status
            record(core, log)
        if not _going(core, task, best, until, stop):
            return DONE
        if not has_room(core, passes):
            return NEED_ROOM
        if not _generation_scored(core, lineage, task, best):
            return INVALID
        lineage.pending[0] = 1


@jit
def evolve_generations_unscheduled(core: Any, lineage: Lineage, task: Any, best: np.ndarray,
                                   until: int, stop: float, log: MetricsLog) -> int:  # fmt: skip
    """`evolve_generations` without a schedule: its code is never compiled for such a run."""
    while _going(core, task, best, until, stop):
        if not has_room(core, 0):
            return NEED_ROOM
        if not _generation_scored(core, lineage, task, best):
            return INVALID
        record(core, log)
    return DONE


@jit(inline=True)
def _going(core: Any, task: Any, best: np.ndarray, until: int, stop: float) -> bool:
    """Whether one more whole generation fits within `until`, unsolved and not halted."""
    size = core.agents.fitness.shape[0]
    return core.agents.reproductions[0] + size <= until and not best[0] >= stop and not halted(task)


@jit(inline=True)
def _generation_scored(core: Any, lineage: Lineage, task: Any, best: np.ndarray) -> bool:
    """The next generation bred and every slot scored, the best kept; False if a child could
    not be scored."""
    next_generation(core, lineage)
    for slot in range(core.agents.fitness.shape[0]):
        if not score(core, slot, task):
            return False
        track_best(core, slot, best)
    return True


@jit(inline=True)
def _scheduled(core: Any, lineage: Lineage, task: Any, best: np.ndarray) -> int:
    """The schedule's passes over the scored generation; the agents they changed scored again."""
    lineage.pending[0] = 0
    return DONE if scheduled_and_scored(core, task, best) else INVALID


@jit
def breed_generation(core: Any, lineage: Lineage, passes: int) -> bool:
    """The next generation bred into the slots, unscored, for a task scored in Python (which
    scores it as one batch, `tasks.batch_loop`); False when it might not fit the stores (grow
    them and call again)."""
    if not has_room(core, passes):
        return False
    next_generation(core, lineage)
    return True
