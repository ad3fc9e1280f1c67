"""A run of generational NEAT (`run.algorithm = "neat"`): the steady-state `Run`, a generation
a step.

The same run directory, checkpoints and best genome as `runner.Run`; the compiled loop is
`tasks.generational.evolve_generations`. The budget `run.reproductions` counts births, as for
rtNEAT: a generation is |P| of them, and a run makes the whole generations that fit within it
(⌊budget / |P|⌋ from the start). `metrics.csv` has one row a generation, with a `generation`
column after `reproduction`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rtneat.config import Config
from rtneat.errors import InvalidGenomeError
from rtneat.evolution.generation_state import (
    fit_lineage,
    lineage_to_dict,
    load_lineage,
    new_lineage,
    with_nursery,
)
from rtneat.evolution.state import check_core, pass_count
from rtneat.experiments.runfiles import METRICS_FIELDS, Reporter
from rtneat.experiments.runner import Run
from rtneat.io.jsonio import load_checkpoint
from rtneat.jit import Compiled, debug_checks
from rtneat.tasks.generational import evolve_generations, evolve_generations_unscheduled
from rtneat.tasks.python import SteadyTask
from rtneat.tasks.steady_state import INVALID, NEED_ROOM, metrics_rows, new_metrics_log, record

GENERATION_METRICS_FIELDS = (METRICS_FIELDS[0], "generation", *METRICS_FIELDS[1:])
STEP_BIRTHS = 250  # a step makes generations of at least this many births in all (or one)


def generational_checkpoint(path: Path) -> bool:
    """Whether the run checkpoint at `path` is a generational run's (its config says)."""
    data = load_checkpoint(path)
    run = data.get("config", {}).get("run", {}) if isinstance(data, dict) else {}
    return isinstance(run, dict) and run.get("algorithm") == "neat"


class GenerationalRun(Run):
    """Generational NEAT on the core: `advance()` evolves whole generations."""

    metrics_fields = GENERATION_METRICS_FIELDS

    def __init__(self, config: Config, seed: int, out_dir: Path | None, *,
                 task: SteadyTask | None = None, fresh: bool = True) -> None:  # fmt: skip
        super().__init__(config, seed, out_dir, task=task, fresh=fresh)
        self.core = with_nursery(self.core)
        self.lineage = new_lineage(config, self.core)
        self._generations_call = Compiled(evolve_generations)
        self._plain_generations_call = Compiled(evolve_generations_unscheduled)

    def advance(self, budget: int, reporter: Reporter | None = None,
                on_checkpoint: Any = None) -> None:  # fmt: skip
        """Whole generations up to `budget` births (see the module's docstring)."""
        left = max(0, budget - self.reproductions)
        super().advance(self.reproductions + left // self.size * self.size, reporter,
                        on_checkpoint)  # fmt: skip

    def _step(self, budget: int) -> None:
        births = max(1, STEP_BIRTHS // self.size) * self.size
        self._evolve(min(budget, self.reproductions + births))

    def _evolve(self, until: int) -> None:
        self._evolve_compiled(until)
        if debug_checks():
            check_core(self.core, self.problem.check_row)

    def _evolve_compiled(self, until: int) -> None:
        generations = max(0, until - self.reproductions) // self.size
        log = new_metrics_log(generations + 1)
        passes = pass_count(self.core)
        while True:
            args = (self.core, self.lineage, self.problem.task, self._best, until,
                    self.stop_fitness, log)  # fmt: skip
            if passes:
                status = self._generations_call(*args, passes)
            else:
                status = self._plain_generations_call(*args)
            if status != NEED_ROOM:
                break
            self.core = self.problem.grow(self.core)
            self.lineage = fit_lineage(self.lineage, self.core)
            self._generations_call.retype()
            self._plain_generations_call.retype()
        if status == INVALID:
            self.consistent = False
            self.problem.raise_error()
            raise InvalidGenomeError("the core bred a genome it cannot score")
        self.metrics.extend(self._numbered(metrics_rows(log)))

    def _record(self) -> None:
        log = new_metrics_log(1)
        record(self.core, log)
        self.metrics.extend(self._numbered(metrics_rows(log)))

    def _numbered(self, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
        """Metrics rows with their generation (a generation is |P| reproductions)."""
        numbered = []
        for row in rows:
            first, *rest = row.items()
            numbered.append(dict([first, ("generation", row["reproduction"] // self.size), *rest]))
        return numbered

    # -- files -----------------------------------------------------------------------------
    def _own_state(self) -> dict[str, Any]:
        return {**super()._own_state(), "lineage": lineage_to_dict(self.lineage, self.core)}

    def _load_own(self, data: dict[str, Any]) -> None:
        self.core = with_nursery(self.core)
        self.lineage = load_lineage(self.lineage, self.core, data["lineage"])

    def _trim_metrics(self) -> None:
        pass  # a row every generation: the last is on the grid
