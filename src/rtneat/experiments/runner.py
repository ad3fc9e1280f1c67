"""Run one experiment with one seed: evolve, log metrics, checkpoint, and write the results.

A run directory holds `config.toml` (the fully resolved config), `metrics.csv`, `best.json`,
`checkpoint.json`, `fitness.png` and `summary.json`. Metrics and the best genome carry no times, so
the same config and seed give byte-identical files; a resumed run continues bit for bit.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from rtneat import __version__
from rtneat.config import Config, config_from_dict, with_added_keys
from rtneat.errors import CheckpointError, ConfigError, InvalidGenomeError
from rtneat.evolution.state import (
    check_core,
    core_to_dict,
    load_core,
    model_state,
    pass_count,
    put_best,
    with_model,
)
from rtneat.experiments.problems import Problem, make_problem
from rtneat.io.checkpoint import check_checkpoint
from rtneat.io.jsonio import atomic_path, load_checkpoint, save_checkpoint, write_json, write_text
from rtneat.io.rundir import RunDirectory
from rtneat.jit import Compiled, debug_checks
from rtneat.tasks.steady_state import (
    INVALID,
    NEED_ROOM,
    evolve,
    metrics_rows,
    new_metrics_log,
    record,
    score_all,
)

METRICS_FIELDS = (
    "reproduction",
    "best_fitness",
    "mean_fitness",
    "species",
    "threshold",
    "best_nodes",
    "best_connections",
)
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


def seed_streams(seed: int) -> tuple[np.random.Generator, np.random.Generator, np.random.Generator]:
    """Independent streams for the initial population, evolution and schedules (SeedSequence)."""
    init, evolution, schedule = np.random.SeedSequence(seed).spawn(3)
    return (
        np.random.default_rng(init),
        np.random.default_rng(evolution),
        np.random.default_rng(schedule),
    )


def format_value(value: Any) -> str:
    """Exact and stable text for a metric: floats by repr (round-trip), the rest by str."""
    return repr(value) if isinstance(value, float) else str(value)


@contextmanager
def interrupt_between_steps() -> Iterator[Callable[[], bool]]:
    """Defer SIGINT: the loop polls the returned callable and stops at a consistent state.

    A checkpoint written after Ctrl-C then holds a whole number of replacements, so a resumed
    run continues exactly. Outside the main thread (no signal handlers there) it never fires.
    """
    if threading.current_thread() is not threading.main_thread():
        yield lambda: False
        return
    pending: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: pending.append(signum))
    try:
        yield lambda: bool(pending)
    finally:
        signal.signal(signal.SIGINT, previous)


class Run:
    """An experiment in progress; `advance()` evolves it, `write_outputs()` saves everything.

    The population lives in the compiled core (`evolution.core`) from the first replacement to
    the last; `Genome` objects appear only in checkpoints, `best.json` and the best genome.
    """

    def __init__(self, config: Config, seed: int, out_dir: Path | None) -> None:
        self.config = config
        self.seed = seed
        self.out_dir = out_dir
        self.problem: Problem = make_problem(config)
        init_rng, evo_rng, self.schedule_rng = seed_streams(seed)
        self.core: Any = self.problem.build(init_rng, evo_rng, self.schedule_rng)
        self._best = np.array([-1.0])
        bad = score_all(self.core, self.problem.task, self._best)
        if bad >= 0:
            raise InvalidGenomeError(f"agent {bad}: its genome cannot be scored")
        # Scored at birth, the initial agents are fully judged: eligible for removal at once.
        self.core.agents.age[:] = math.ceil(config.population.min_lifetime)
        self._evolve_call = Compiled(evolve)  # typed once: a call then costs µs, not ms
        self.metrics: list[dict[str, Any]] = []
        self.wall_s = 0.0
        self._record()

    # -- evolution -------------------------------------------------------------------------
    @property
    def size(self) -> int:
        return int(self.core.agents.fitness.shape[0])

    @property
    def reproductions(self) -> int:
        return int(self.core.agents.reproductions[0])

    @property
    def best_fitness(self) -> float:
        return float(self._best[0])

    @property
    def best_genome(self) -> dict[str, Any]:
        """The best genome so far, in its JSON form (`best.json`)."""
        return self.problem.encode(self.core.pop, self.size)

    @property
    def genomes(self) -> list[dict[str, Any]]:
        """The population's genomes, in their JSON form."""
        return [self.problem.encode(self.core.pop, slot) for slot in range(self.size)]

    @property
    def solved(self) -> bool:
        return self.best_fitness >= self.config.run.stop_fitness

    def advance(
        self,
        budget: int,
        reporter: Reporter | None = None,
        on_checkpoint: Callable[[], None] | None = None,
    ) -> None:
        """Evolve until `budget` reproductions or the stop fitness, whichever comes first.

        Compiled code runs up to 250 replacements a call (so progress shows and Ctrl-C is
        answered within milliseconds), never past the next checkpoint.
        """
        reporter = reporter or SilentReporter()
        every = self.config.run.checkpoint_every
        reporter.start(budget, self.reproductions)
        started = time.perf_counter()
        with interrupt_between_steps() as interrupted:
            try:
                while self.reproductions < budget and not self.solved:
                    if interrupted():  # Ctrl-C lands between replacements, never inside one
                        raise KeyboardInterrupt
                    until = min(budget, self.reproductions + 250)
                    if every:
                        until = min(until, _next_multiple(self.reproductions, every))
                    self._evolve(until)
                    reporter.update(self.reproductions, self.best_fitness)
                    if every and self.reproductions % every == 0 and on_checkpoint:
                        self.wall_s += time.perf_counter() - started
                        started = time.perf_counter()
                        on_checkpoint()
            finally:
                self.wall_s += time.perf_counter() - started
                reporter.update(self.reproductions, self.best_fitness)
                reporter.finish()
        if self.metrics[-1]["reproduction"] != self.reproductions:
            self._record()

    def _evolve(self, until: int) -> None:
        if debug_checks():  # one replacement at a time, every row and species checked after it
            while self.reproductions < until and not self.solved:
                before = self.reproductions
                self._evolve_compiled(self.reproductions + 1)
                check_core(self.core, self.problem.check_row)
                if self.reproductions == before:
                    break
            return
        self._evolve_compiled(until)

    def _evolve_compiled(self, until: int) -> None:
        run = self.config.run
        log = new_metrics_log(max(0, until - self.reproductions) // run.metrics_every + 1)
        passes = pass_count(self.core)
        while True:
            status = self._evolve_call(self.core, self.problem.task, self._best, until,
                                       run.stop_fitness, run.metrics_every, log, passes)  # fmt: skip
            if status != NEED_ROOM:
                break
            self.core = self.problem.grow(self.core)
            self._evolve_call.retype()
        self.metrics.extend(metrics_rows(log))
        if status == INVALID:
            raise InvalidGenomeError("the core bred a genome it cannot score")

    def _record(self) -> None:
        """A metrics row of the population as it is."""
        log = new_metrics_log(1)
        record(self.core, log)
        self.metrics.extend(metrics_rows(log))

    def summary(self) -> Summary:
        return Summary(
            experiment=self.config.experiment.name,
            seed=self.seed,
            solved=self.solved,
            reproductions=self.reproductions,
            best_fitness=self.best_fitness,
            wall_s=round(self.wall_s, 3),
        )

    # -- files -----------------------------------------------------------------------------
    def checkpoint_state(self) -> dict[str, Any]:
        return {
            "rtneat_version": __version__,
            "config": self.config.to_dict(),
            "seed": self.seed,
            "problem": self.problem.state(self.core),
            "population": core_to_dict(self.core, self.problem.encode),
            "schedule_rng": self.schedule_rng.bit_generator.state,
            "schedule": model_state(self.core),
            "best_fitness": self.best_fitness,
            "best_genome": self.best_genome,
            "metrics": self.metrics,
            "wall_s": self.wall_s,
        }

    @classmethod
    def from_checkpoint(cls, path: Path) -> Run:
        data = load_checkpoint(path)
        check_checkpoint(path, data, METRICS_FIELDS)
        try:
            config = config_from_dict(with_added_keys(data["config"]))
            run = cls(config, int(data["seed"]), path.parent)
            problem = run.problem
            core = problem.load_state(run.core, data["problem"])
            core = load_core(core, data["population"], problem.put)
            core = with_model(core, data.get("schedule", {}))
            run.schedule_rng.bit_generator.state = data["schedule_rng"]
            run._best[0] = float(data["best_fitness"])
            core = put_best(core, data["best_genome"], problem.put)
            run.core = core
            run.metrics = list(data["metrics"])
            run.wall_s = float(data["wall_s"])
        except ConfigError as exc:
            raise CheckpointError(f"{path}: the config inside is not valid ({exc})") from None
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
            raise CheckpointError(
                f"{path}: checkpoint is incomplete or corrupt ({exc!r})"
            ) from None
        except CheckpointError:
            raise
        except Exception as exc:  # an invalid genome inside, for instance
            raise CheckpointError(f"{path}: checkpoint holds invalid data ({exc})") from None
        # The last metrics row may sit off the every-N grid (the end of a run); a continued run
        # would not have written it, so drop it to keep resumed files equal to straight runs.
        every = config.run.metrics_every
        if run.metrics and run.metrics[-1]["reproduction"] % every and len(run.metrics) > 1:
            if run.metrics[-1]["reproduction"] == run.reproductions and not run.solved:
                run.metrics.pop()
        return run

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
        writer.writerow(METRICS_FIELDS)
        for row in self.metrics:
            writer.writerow([format_value(row[f]) for f in METRICS_FIELDS])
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
        write_json(self.out_dir / "summary.json", asdict(summary))
        return summary


def _next_multiple(value: int, every: int) -> int:
    return (value // every + 1) * every


def warm_up_core(config: Config) -> None:
    """Compile (or load from numba's cache) everything a run of `config` calls, on a run of four
    agents: the same types, so the real run then starts at full speed."""
    small = config.replace(
        population=dataclasses.replace(config.population, size=4, target_species=1),
        run=dataclasses.replace(config.run, checkpoint_every=0),
    )
    Run(small, 0, None).advance(3)


class EarlierRunKept(KeyboardInterrupt):
    """Interrupted before the new run's first checkpoint: the run it was to replace is kept."""


def run_experiment(
    config: Config,
    seed: int,
    out_dir: Path | None = None,
    reporter: Reporter | None = None,
    *,
    overwrite: bool = False,
) -> Run:
    """Run one experiment to its budget or stop fitness; writes files when `out_dir` is given.

    The directory is locked while the run writes it. Replacing an earlier run (`overwrite`),
    the new one writes into a staging sibling swapped in at its first checkpoint (or its end),
    so a run that fails or is interrupted before then leaves the earlier one as it was. A run
    that fails never writes the summary: no failed directory looks like a finished run.
    """
    run = Run(config, seed, out_dir)
    if out_dir is None:
        run.advance(config.run.reproductions, reporter)
        return run
    hint = f"continue it with `rtneat resume {out_dir}`, or pass --overwrite or another --out"
    with RunDirectory(out_dir, RUN_FILES, overwrite, hint) as directory:
        run.out_dir = directory.working

        def checkpoint() -> None:
            run.write_checkpoint()
            run.out_dir = directory.commit()

        try:
            run.write_config()
            run.write_checkpoint()
            run.advance(config.run.reproductions, reporter, on_checkpoint=checkpoint)
        except KeyboardInterrupt:
            if directory.staging is not None:
                raise EarlierRunKept from None
            run.write_outputs()  # what was done is saved and resumable
            raise
        except BaseException:
            if directory.staging is None and directory.created:
                directory.discard()
            raise
        run.write_outputs()
        run.out_dir = directory.commit()
    return run
