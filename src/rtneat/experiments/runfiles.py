"""What every kind of run shares, below both: its directory's files, its summary, its loop.

`RunFiles` is the base of the steady-state `runner.Run` and the real-time Gymnasium
`gym_realtime.RealtimeGymRun`: it writes `RUN_FILES` (config.toml, metrics.csv, best.json,
checkpoint.json, fitness.png, summary.json), records metrics rows, and drives `advance`, the loop
of steps with progress, Ctrl-C between steps and a checkpoint each `run.checkpoint_every`
reproductions. A subclass gives one step (`_step`) and its state. Both runners import this
module, and the runner imports the real-time one, so the imports point one way.
"""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Protocol

from rtneat.config import Config
from rtneat.interrupts import interrupt_between_steps
from rtneat.io.checkpoint import check_checkpoint
from rtneat.io.jsonio import atomic_path, load_checkpoint, save_checkpoint, write_json, write_text
from rtneat.tasks.steady_state import metrics_rows, new_metrics_log, record
from rtneat.version import __version__

METRICS_FIELDS = (
    "reproduction",
    "best_fitness",
    "mean_fitness",
    "species",
    "threshold",
    "best_nodes",
    "best_connections",
)
CHECKPOINT_GAP = 19  # evolve at least 19 times a checkpoint's writing time before the next one
RUN_FILES = (
    "config.toml",
    "metrics.csv",
    "best.json",
    "checkpoint.json",
    "fitness.png",
    "summary.json",
)


@dataclass(frozen=True)
class Summary:
    experiment: str
    seed: int
    solved: bool
    reproductions: int
    best_fitness: float
    wall_s: float


class Reporter(Protocol):
    def start(self, total: int, done: int) -> None: ...

    def update(self, done: int, best_fitness: float) -> None: ...

    def finish(self) -> None: ...


class SilentReporter:
    def start(self, total: int, done: int) -> None:
        pass

    def update(self, done: int, best_fitness: float) -> None:
        pass

    def finish(self) -> None:
        pass


def format_value(value: Any) -> str:
    """Exact and stable text for a metric: floats by repr (round-trip), the rest by str."""
    return repr(value) if isinstance(value, float) else str(value)


def read_checkpoint(path: Path) -> dict[str, Any]:
    """A run's checkpoint, refused unless it is whole and consistent (`io.checkpoint`)."""
    data = load_checkpoint(path)
    check_checkpoint(path, data, METRICS_FIELDS)
    return data


def crossed(before: int, after: int, every: int) -> bool:
    """Whether going from `before` to `after` reproductions passed a multiple of `every`."""
    return after // every > before // every


class RunFiles:
    """A run in progress and what it writes into its directory (`RUN_FILES`). The subclass
    gives `config`, `seed`, `out_dir`, `metrics`, `wall_s`, `consistent`, the `core` its
    metrics are recorded from, `reproductions`, `best_fitness`, `solved`, `best_genome`,
    `checkpoint_state()`, one step of evolution (`_step`) and `summary_fields()` (the task's
    extra summary fields)."""

    config: Config
    seed: int
    out_dir: Path | None
    metrics_fields: tuple[str, ...] = METRICS_FIELDS  # the columns of metrics.csv
    metrics: list[dict[str, Any]]
    wall_s: float
    # False once an exception inside a Python fitness left a replacement unfinished: the last
    # checkpoint written is then the state to resume from.
    consistent: bool

    @property
    def reproductions(self) -> int:
        raise NotImplementedError

    @property
    def best_fitness(self) -> float:
        raise NotImplementedError

    @property
    def solved(self) -> bool:
        raise NotImplementedError

    @property
    def best_genome(self) -> dict[str, Any]:
        raise NotImplementedError

    def checkpoint_state(self) -> dict[str, Any]:
        """The fields every run's checkpoint holds (`io.checkpoint.validate_checkpoint` checks
        them), with the kind's own (`_own_state`)."""
        return {
            "rtneat_version": __version__,
            "config": self.config.to_dict(),
            "seed": self.seed,
            **self._own_state(),
            "best_fitness": self.best_fitness,
            "best_genome": self.best_genome,
            "metrics": self.metrics,
            "wall_s": self.wall_s,
        }

    def _own_state(self) -> dict[str, Any]:
        raise NotImplementedError

    def _load_shared(self, data: dict[str, Any]) -> None:
        """The shared fields of a checkpoint read back (`read_checkpoint` checked them)."""
        self.metrics = list(data["metrics"])
        self.wall_s = float(data["wall_s"])

    def summary_fields(self) -> dict[str, Any]:
        return {}

    # -- the loop ---------------------------------------------------------------------------
    def _core(self) -> Any:
        """The compiled core whose population the metrics describe."""
        raise NotImplementedError

    def _step(self, budget: int) -> None:
        """Evolve some reproductions towards `budget`, never past the next checkpoint."""
        raise NotImplementedError

    def _watch(self, interrupted: Callable[[], bool]) -> None:
        """Before the loop: what else must answer Ctrl-C (a Python fitness)."""

    def advance(
        self,
        budget: int,
        reporter: Reporter | None = None,
        on_checkpoint: Callable[[], None] | None = None,
    ) -> None:
        """Evolve until `budget` reproductions or a solve, whichever comes first, with progress,
        a checkpoint each `run.checkpoint_every` reproductions (skipped while the last one's
        writing time is more than 5 % of the time since: a long run of a fast task would
        otherwise spend a third of its time writing), and Ctrl-C answered between steps
        (never inside a replacement)."""
        reporter = reporter or SilentReporter()
        every = self.config.run.checkpoint_every
        reporter.start(budget, self.reproductions)
        started = written = time.perf_counter()
        cost = 0.0  # the last checkpoint's time: the next waits CHECKPOINT_GAP times as long
        with interrupt_between_steps() as interrupted:
            self._watch(interrupted)
            try:
                while self.reproductions < budget and not self.solved:
                    if interrupted():
                        raise KeyboardInterrupt
                    before = self.reproductions
                    self._step(budget)
                    if self.reproductions == before:
                        continue
                    reporter.update(self.reproductions, self.best_fitness)
                    if every and crossed(before, self.reproductions, every) and on_checkpoint:
                        now = time.perf_counter()
                        if now - written >= CHECKPOINT_GAP * cost:
                            self.wall_s += now - started
                            on_checkpoint()
                            written = started = time.perf_counter()
                            cost = written - now
            finally:
                self.wall_s += time.perf_counter() - started
                reporter.update(self.reproductions, self.best_fitness)
                reporter.finish()
        if self.metrics[-1]["reproduction"] != self.reproductions:
            self._record()

    def _record(self) -> None:
        """A metrics row of the population as it is."""
        log = new_metrics_log(1)
        record(self._core(), log)
        self.metrics.extend(metrics_rows(log))

    # -- files ------------------------------------------------------------------------------
    def summary(self) -> Summary:
        return Summary(
            experiment=self.config.experiment.name,
            seed=self.seed,
            solved=self.solved,
            reproductions=self.reproductions,
            best_fitness=self.best_fitness,
            wall_s=round(self.wall_s, 3),
        )

    def save_interrupted(self) -> None:
        """After Ctrl-C: write everything, unless the interrupt landed inside a Python fitness
        mid-replacement; the directory then keeps its last checkpoint, which resumes exactly."""
        if self.consistent:
            self.write_outputs()

    def write_config(self) -> None:
        assert self.out_dir is not None
        write_text(self.out_dir / "config.toml", self.config.to_toml())

    def write_checkpoint(self) -> None:
        assert self.out_dir is not None
        save_checkpoint(self.out_dir / "checkpoint.json", self.checkpoint_state())
        self._write_metrics()

    def _write_metrics(self) -> None:
        assert self.out_dir is not None
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(self.metrics_fields)
        for row in self.metrics:
            writer.writerow([format_value(row[f]) for f in self.metrics_fields])
        write_text(self.out_dir / "metrics.csv", buffer.getvalue())

    def write_outputs(self) -> Summary:
        """Checkpoint, metrics, best genome, plot and summary: everything a finished run leaves."""
        from rtneat.analysis.plots import plot_fitness

        assert self.out_dir is not None
        self.write_checkpoint()
        write_json(self.out_dir / "best.json", self.best_genome)
        with atomic_path(self.out_dir / "fitness.png") as png:
            plot_fitness(self.metrics, png, self.config.experiment.name)
        summary = self.summary()
        write_json(self.out_dir / "summary.json", asdict(summary) | self.summary_fields())
        return summary
