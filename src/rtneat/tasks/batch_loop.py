"""The steady-state loop of a task scored in Python (a user's function, a Gymnasium env):
the core breeds in compiled code, Python scores, a batch of children at a time.

One step: the core breeds `evaluation.batch` (K) children in a row from the population as it
stands (`breed_children`: each a full rtNEAT replacement; a child of the batch waits unscored at
fitness 0, as a newborn does in real time, so it is younger than m and never removed before it
is scored); the task scores the K networks, at once if it can (`evaluate_batch`: a Gymnasium
task plays them on its workers) or one after another; their scores go in in child order, the
best genome kept; then, once per child, the schedule's passes mutate and the mutated agents are
scored again. K = 1 is one replacement at a time, scored at birth, as the truth tables are.

The task's natural scores (`natural`, one per slot) are what is printed and written (metrics,
best fitness); the core selects on their raw fitness, `task.fitness_transform` of them, which
"rank" computes from the whole population's scores after every batch (`tasks.python`).

A random task (a Gymnasium env's episodes) makes a score one draw, and the population's leaders
lead partly by luck; in steady state nobody is scored twice, so they would stay. With
`task.rescore` = r, the r best agents by score as the population stands when a batch is bred
are scored again beside the batch's children (in the same call: the workers play both), and an
agent's score is the mean of all its evaluations (real time does the same by nature: its brains
play on). The run's best genome is the best by that mean: when the agent that holds it is
scored again, the best score follows its mean, down too.
"""

from __future__ import annotations

from collections.abc import Callable, Collection
from typing import Any

import numpy as np

from rtneat.errors import InvalidGenomeError
from rtneat.jit import Compiled
from rtneat.tasks.python import Evaluator
from rtneat.tasks.python import ranks as rank_fitness
from rtneat.tasks.steady_state import (
    DONE,
    NEED_ROOM,
    MetricsLog,
    breed_children,
    keep_best,
    record,
    scheduled,
    slot_code,
)


class BatchLoop:
    """A Python task's steady loop over a core it does not own: `grow` replaces it when a
    birth might not fit (the caller reads `core` back after each call)."""

    def __init__(self, evaluator: Evaluator, size: int, batch: int,
                 grow: Callable[[Any], Any], rescore: int = 0) -> None:  # fmt: skip
        self.evaluator = evaluator
        self.batch = batch
        self.grow = grow
        self.rescore = rescore
        self.natural = np.full(size, -np.inf)  # each slot's score; -inf while unscored
        self.plays = np.zeros(size, dtype=np.int64)  # evaluations its score is the mean of
        self.kept = -1  # the slot whose genome is the run's best (row |P|), while it lives
        self.halt = False  # the task is solved, or Ctrl-C was seen during a batch
        self._breed = Compiled(breed_children)
        self._code = Compiled(slot_code)
        self._keep = Compiled(keep_best)

    # -- scoring ----------------------------------------------------------------------------
    def score(self, core: Any, slots: list[int], best: np.ndarray,
              again: Collection[int] = ()) -> None:  # fmt: skip
        """Score `slots` (one batch; those in `again` were scored before, and their score
        becomes the mean of all their evaluations), their fitness set in order and the best
        genome kept."""
        codes = []
        for slot in slots:
            ints, floats, cyclic = self._code(core, slot)
            if cyclic:
                raise InvalidGenomeError(f"agent {slot}: the core bred a cyclic genome")
            codes.append((ints, floats))
        values = self.evaluator.evaluate_batch(slots, codes)
        natural, plays = self.natural, self.plays
        for slot, value in zip(slots, values, strict=True):
            if slot in again:
                natural[slot] = (natural[slot] * plays[slot] + value) / (plays[slot] + 1)
                plays[slot] += 1
            else:
                natural[slot], plays[slot] = value, 1
                if slot == self.kept:  # a child replaced the best's agent: row |P| keeps it
                    self.kept = -1
        raw = self.evaluator.raw_fitness(natural, slots)
        fitness, row_fitness = core.agents.fitness, core.pop.fitness
        if raw is None:  # a rank: every agent's raw fitness moves with the new scores
            ranks = rank_fitness(natural)
            fitness[:] = ranks
            row_fitness[: ranks.shape[0]] = ranks
        else:
            for slot, value in zip(slots, raw, strict=True):
                fitness[slot] = row_fitness[slot] = value
        looked = list(zip(slots, codes, strict=True))
        if self.kept in slots:  # scored again: the best's score is its new mean, and the
            best[0] = natural[self.kept]  # population's best by score may now beat it
            top = int(np.argmax(natural))
            looked.append((top, self._code(core, top)[:2]))
        for slot, (ints, floats) in looked:  # strictly better
            if natural[slot] > best[0]:
                best[0], self.kept = natural[slot], slot
                self._keep(core, slot)
                self.evaluator.kept(ints, floats, float(natural[slot]))
        self.halt = self.evaluator.halted()

    def leaders(self) -> list[int]:
        """The `rescore` best agents by score (ties to the lower slot), to be scored again."""
        if not self.rescore:
            return []
        return np.argsort(-self.natural, kind="stable")[: self.rescore].tolist()

    def score_initial(self, core: Any, best: np.ndarray) -> None:
        """The initial population in slot order, a batch at a time; it stops at the batch
        that solves the run (a solver is found as soon as it is scored)."""
        size = self.natural.shape[0]
        for start in range(0, size, self.batch):
            self.score(core, list(range(start, min(size, start + self.batch))), best)
            if self.halt:
                return

    # -- evolving ---------------------------------------------------------------------------
    def evolve(self, core: Any, best: np.ndarray, until: int, stop: float, metrics_every: int,
               log: MetricsLog, passes: int) -> tuple[Any, int]:  # fmt: skip
        """Breed and score batches until `until` reproductions, a best score ≥ `stop`, or the
        task halts: the core (grown, perhaps) and why it returned (`steady_state`'s codes)."""
        while core.agents.reproductions[0] < until and not best[0] >= stop and not self.halt:
            before = int(core.agents.reproductions[0])
            wanted = min(self.batch, until - before)
            leaders = self.leaders()  # chosen from the population as it stands
            slots: list[int] = []
            while len(slots) < wanted:
                out = np.zeros(wanted - len(slots), dtype=np.int64)
                bred, status = self._breed(core, passes, out)
                slots.extend(out[:bred].tolist())
                if status == NEED_ROOM:
                    core = self._grown(core)
                elif status != DONE:
                    if slots:
                        self.score(core, slots, best)
                    return core, status
            again = [slot for slot in leaders if slot not in slots]  # (a leader is never
            self.score(core, slots + again, best, again)  # removed, but if it were: its child)
            for _ in slots if passes else ():
                core = self.schedule(core, passes, best)
            after = int(core.agents.reproductions[0])
            if after // metrics_every > before // metrics_every:
                self.record(core, log)
        return core, DONE

    def schedule(self, core: Any, passes: int, best: np.ndarray) -> Any:
        """The schedule's passes once, the agents they changed scored again (one batch)."""
        changed = scheduled(core, passes)
        while changed is None:
            core = self._grown(core)
            changed = scheduled(core, passes)
        if len(changed):
            self.score(core, list(dict.fromkeys(changed.tolist())), best)
        return core

    def _grown(self, core: Any) -> Any:
        core = self.grow(core)
        for call in (self._breed, self._code, self._keep):
            call.retype()
        return core

    def record(self, core: Any, log: MetricsLog) -> None:
        """A metrics row of the population as it is, in its natural scores."""
        record(core, log)
        k = int(log.count[0]) - 1
        # The scored slots (a run its first batches solved has others; a resumed run, before
        # `restore`, none).
        scored = self.natural[np.isfinite(self.natural)]
        if not scored.size:
            return
        log.best_fitness[k] = np.max(scored)
        log.mean_fitness[k] = np.sum(scored) / scored.shape[0]

    # -- checkpoints -------------------------------------------------------------------------
    def state(self) -> dict[str, Any]:
        """The slots' scores as JSON (None: not scored, in a run its first batches solved),
        how many evaluations each is the mean of, and the best's slot."""
        return {
            "natural": [v if np.isfinite(v) else None for v in self.natural.tolist()],
            "plays": self.plays.tolist(),
            "kept": self.kept,
        }

    def restore(self, data: dict[str, Any] | None, core: Any) -> None:
        """The scores a checkpoint kept, `core` being the population it holds (a checkpoint of
        an older rtneat kept none: the raw fitness stands in, the score under its transform)."""
        if data is None:
            self.natural[:] = core.agents.fitness
            self.plays[:] = 1
            return
        self.natural[:] = [-np.inf if v is None else v for v in data["natural"]]
        self.plays[:] = data["plays"]
        self.kept = int(data["kept"])
