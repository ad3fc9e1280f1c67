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
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, TypeAlias

import numpy as np

from rtneat import __version__
from rtneat.config import (
    PYTHON_FITNESS_TASKS,
    Config,
    TaskConfig,
    check_min_lifetime,
    config_from_dict,
    validate,
    with_added_keys,
)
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
from rtneat.interrupts import interrupt_between_steps
from rtneat.io.checkpoint import check_checkpoint
from rtneat.io.jsonio import atomic_path, load_checkpoint, save_checkpoint, write_json, write_text
from rtneat.io.rundir import RunDirectory
from rtneat.jit import Compiled, debug_checks
from rtneat.tasks.python import FunctionTask, SteadyTask
from rtneat.tasks.steady_state import (
    INVALID,
    NEED_ROOM,
    evolve,
    metrics_rows,
    new_metrics_log,
    record,
    score_all,
)

if TYPE_CHECKING:
    from rtneat.experiments.gym_realtime import RealtimeGymRun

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


class RunFiles:
    """What every kind of run writes into its directory (`RUN_FILES`): the subclass gives
    `config`, `out_dir`, `metrics`, `best_genome`, `checkpoint_state()`, `summary()` and
    `summary_fields()` (the task's extra summary fields)."""

    config: Config
    out_dir: Path | None
    metrics: list[dict[str, Any]]

    @property
    def best_genome(self) -> dict[str, Any]:
        raise NotImplementedError

    def checkpoint_state(self) -> dict[str, Any]:
        raise NotImplementedError

    def summary(self) -> Summary:
        raise NotImplementedError

    def summary_fields(self) -> dict[str, Any]:
        return {}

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
        write_json(self.out_dir / "summary.json", asdict(summary) | self.summary_fields())
        return summary


class Run(RunFiles):
    """An experiment in progress; `advance()` evolves it, `write_outputs()` saves everything.

    The population lives in the compiled core (`evolution.core`) from the first replacement to
    the last; `Genome` objects appear only in checkpoints, `best.json` and the best genome.
    """

    def __init__(
        self,
        config: Config,
        seed: int,
        out_dir: Path | None,
        *,
        task: SteadyTask | None = None,
        fresh: bool = True,
    ) -> None:
        """A run of `config` from `seed`; `task` scores it in Python in place of the config's
        task (`rtneat.evolve`). `fresh=False` skips scoring the initial population: a
        checkpoint's state replaces it (resume)."""
        validate(config)  # a Config built in Python has not been through the loader
        check_min_lifetime(config, config.run.reproductions)
        self.config = config
        self.seed = seed
        self.out_dir = out_dir
        self.problem: Problem = make_problem(config, seed, task)
        init_rng, evo_rng, self.schedule_rng = seed_streams(seed)
        self.core: Any = self.problem.build(init_rng, evo_rng, self.schedule_rng)
        self._best = np.array([-1.0])
        # False once an exception inside a Python fitness left a replacement unfinished: the
        # last checkpoint written is then the state to resume from.
        self.consistent = True
        if fresh:
            bad = score_all(self.core, self.problem.task, self._best)
            if bad >= 0:
                self.problem.raise_error()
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
    def stop_fitness(self) -> float:
        """`run.stop_fitness`; none for a Gymnasium task, which its verification solves (a raw
        fitness there is a return, like CartPole's 500, far above any default stop)."""
        return math.inf if self.config.task.type == "gymnasium" else self.config.run.stop_fitness

    @property
    def solved(self) -> bool:
        return self.best_fitness >= self.stop_fitness or self.problem.solved()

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
            self.problem.watch(interrupted)  # a Python fitness stops the loop on Ctrl-C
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
                                       self.stop_fitness, run.metrics_every, log, passes)  # fmt: skip
            if status != NEED_ROOM:
                break
            self.core = self.problem.grow(self.core)
            self._evolve_call.retype()
        if status == INVALID:
            self.consistent = False  # a replacement is unfinished: never checkpoint this state
            self.problem.raise_error()
            raise InvalidGenomeError("the core bred a genome it cannot score")
        self.metrics.extend(metrics_rows(log))

    def _record(self) -> None:
        """A metrics row of the population as it is."""
        log = new_metrics_log(1)
        record(self.core, log)
        self.metrics.extend(metrics_rows(log))

    def save_interrupted(self) -> None:
        """After Ctrl-C: write everything, unless the interrupt landed inside a Python fitness
        mid-replacement; the directory then keeps its last checkpoint, which resumes exactly."""
        if self.consistent:
            self.write_outputs()

    def summary_fields(self) -> dict[str, Any]:
        return dict(self.problem.summary_fields())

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
            "population": core_to_dict(self.core, self.problem.encode_state),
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
            run = cls(config, int(data["seed"]), path.parent, fresh=False)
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


def _next_multiple(value: int, every: int) -> int:
    return (value // every + 1) * every


def warm_up_core(config: Config) -> None:
    """Compile (or load from numba's cache) everything a run of `config` calls, on a run of four
    agents: the same types, so the real run then starts at full speed. A task scored in Python
    is stood in for by a constant function (the compiled code is the same for every such task),
    so warming up never calls the user's code."""
    small = config.replace(
        population=dataclasses.replace(config.population, size=4, target_species=1),
        run=dataclasses.replace(config.run, checkpoint_every=0, reproductions=3),
    )
    if config.task.type == "gymnasium" and config.task.mode == "realtime":
        from rtneat.experiments.gym_realtime import warm_up_realtime

        warm_up_realtime(config)
    stand_in = None
    if config.task.type in PYTHON_FITNESS_TASKS:
        small = small.replace(
            task=TaskConfig(type="python", inputs=1, outputs=1),
            population=dataclasses.replace(small.population, min_lifetime=1.0),
        )
        stand_in = FunctionTask(lambda network: 0.5, 1, 1)
    Run(small, 0, None, task=stand_in).advance(3)


def open_run(config: Config, seed: int, out_dir: Path | None = None,
             task: SteadyTask | None = None) -> AnyRun:  # fmt: skip
    """A new run of `config`: steady state (`Run`), or a Gymnasium task in real time."""
    if config.task.type == "gymnasium" and config.task.mode == "realtime":
        from rtneat.experiments.gym_realtime import RealtimeGymRun

        return RealtimeGymRun(config, seed, out_dir)
    return Run(config, seed, out_dir, task=task)


def load_run(path: Path) -> AnyRun:
    """The run a checkpoint holds, of whichever kind, ready to continue."""
    from rtneat.experiments.gym_realtime import RealtimeGymRun, realtime_checkpoint

    if realtime_checkpoint(path):
        return RealtimeGymRun.from_checkpoint(path)
    return Run.from_checkpoint(path)


AnyRun: TypeAlias = "Run | RealtimeGymRun"


class EarlierRunKept(KeyboardInterrupt):
    """Interrupted before the new run's first checkpoint: the run it was to replace is kept."""


def run_experiment(
    config: Config,
    seed: int,
    out_dir: Path | None = None,
    reporter: Reporter | None = None,
    *,
    overwrite: bool = False,
    task: SteadyTask | None = None,
) -> AnyRun:
    """Run one experiment to its budget or stop fitness; writes files when `out_dir` is given.

    The directory is locked while the run writes it. Replacing an earlier run (`overwrite`),
    the new one writes into a staging sibling swapped in at its first checkpoint (or its end),
    so a run that fails or is interrupted before then leaves the earlier one as it was. A run
    that fails never writes the summary: no failed directory looks like a finished run.
    """
    run = open_run(config, seed, out_dir, task)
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
            run.save_interrupted()  # what was done is saved and resumable
            raise
        except BaseException:
            if directory.staging is None and directory.created:
                directory.discard()
            raise
        run.write_outputs()
        run.out_dir = directory.commit()
    return run
