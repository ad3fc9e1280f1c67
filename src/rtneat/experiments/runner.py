"""Run one experiment with one seed: evolve, log metrics, checkpoint, and write the results.

A run directory holds `config.toml` (the fully resolved config), `metrics.csv`, `best.json`,
`checkpoint.json`, `fitness.png` and `summary.json`. Metrics and the best genome carry no times, so
the same config and seed give byte-identical files; a resumed run continues bit for bit.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np

from rtneat.config import (
    PYTHON_FITNESS_TASKS,
    Config,
    EvaluationConfig,
    TaskConfig,
    check_min_lifetime,
    config_from_dict,
    validate,
    with_added_keys,
)
from rtneat.errors import ConfigError, InvalidGenomeError, RtneatError
from rtneat.evolution.generation_state import (
    fit_lineage,
    lineage_to_dict,
    load_lineage,
    new_lineage,
    with_nursery,
)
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
from rtneat.experiments.runfiles import (
    METRICS_FIELDS,
    RUN_FILES,
    Reporter,
    RunFiles,
    read_checkpoint,
)
from rtneat.io.checkpoint import refused_as_corrupt
from rtneat.io.jsonio import load_checkpoint
from rtneat.io.rundir import RunDirectory
from rtneat.jit import Compiled, debug_checks
from rtneat.tasks.generational import (
    breed_generation,
    evolve_generations,
    evolve_generations_unscheduled,
)
from rtneat.tasks.python import FunctionTask, SteadyTask, as_task
from rtneat.tasks.steady_state import (
    INVALID,
    NEED_ROOM,
    evolve,
    evolve_unscheduled,
    metrics_rows,
    new_metrics_log,
    record,
    score_all,
)

if TYPE_CHECKING:
    from rtneat.experiments.gym_realtime import RealtimeGymRun
    from rtneat.tasks.batch_loop import BatchLoop


def seed_streams(seed: int) -> tuple[np.random.Generator, np.random.Generator, np.random.Generator]:
    """Independent streams for the initial population, evolution and schedules (SeedSequence)."""
    init, evolution, schedule = np.random.SeedSequence(seed).spawn(3)
    return (
        np.random.default_rng(init),
        np.random.default_rng(evolution),
        np.random.default_rng(schedule),
    )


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
        started = time.perf_counter()
        validate(config)  # a Config built in Python has not been through the loader
        check_min_lifetime(config, config.run.reproductions)
        self.config = config
        self.seed = seed
        self.out_dir = out_dir
        self.problem: Problem = make_problem(config, seed, task)
        init_rng, evo_rng, self.schedule_rng = seed_streams(seed)
        self.core: Any = self.problem.build(init_rng, evo_rng, self.schedule_rng)
        self._best = np.array([-1.0])
        self.consistent = True
        self.loop: BatchLoop | None = getattr(self.problem, "loop", None)  # scored in Python
        if fresh and self.loop is not None:
            self._best[0] = -math.inf  # a score may be any number
            self.loop.score_initial(self.core, self._best)
        elif fresh:
            bad = score_all(self.core, self.problem.task, self._best)
            if bad >= 0:
                raise InvalidGenomeError(f"agent {bad}: its genome cannot be scored")
        # Scored at birth, the initial agents are fully judged: eligible for removal at once.
        self.core.agents.age[:] = math.ceil(config.population.min_lifetime)
        self._evolve_call = Compiled(evolve)  # typed once: a call then costs µs, not ms
        self._plain_call = Compiled(evolve_unscheduled)  # a schedule of no passes
        self.metrics: list[dict[str, Any]] = []
        # Building and scoring the initial population count: a run it solves took that, not 0 s.
        self.wall_s = time.perf_counter() - started if fresh else 0.0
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

    def _core(self) -> Any:
        return self.core

    def _watch(self, interrupted: Callable[[], bool]) -> None:
        self.problem.watch(interrupted)  # a Python fitness stops the loop on Ctrl-C

    def _step(self, budget: int) -> None:
        """Compiled code runs up to 250 replacements a call (so progress shows and Ctrl-C is
        answered within milliseconds), never past the next checkpoint."""
        until = min(budget, self.reproductions + 250)
        every = self.config.run.checkpoint_every
        if every:
            until = min(until, _next_multiple(self.reproductions, every))
        self._evolve(until)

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
        if self.loop is not None:
            try:
                self.core, status = self.loop.evolve(self.core, self._best, until,
                                                     self.stop_fitness, run.metrics_every, log,
                                                     passes)  # fmt: skip
            except BaseException:
                self.consistent = False  # a batch is unscored: never checkpoint this state
                raise
            self.metrics.extend(metrics_rows(log))
            return
        while True:
            args = (self.core, self.problem.task, self._best, until, self.stop_fitness,
                    run.metrics_every, log)  # fmt: skip
            status = self._evolve_call(*args, passes) if passes else self._plain_call(*args)
            if status != NEED_ROOM:
                break
            self.core = self.problem.grow(self.core)
            self._evolve_call.retype()
            self._plain_call.retype()
        if status == INVALID:
            self.consistent = False  # a replacement is unfinished: never checkpoint this state
            raise InvalidGenomeError("the core bred a genome it cannot score")
        self.metrics.extend(metrics_rows(log))

    def summary_fields(self) -> dict[str, Any]:
        return dict(self.problem.summary_fields())

    def _record(self) -> None:
        if self.loop is None:
            super()._record()
            return
        log = new_metrics_log(1)
        self.loop.record(self.core, log)
        self.metrics.extend(metrics_rows(log))

    # -- files -----------------------------------------------------------------------------
    def _own_state(self) -> dict[str, Any]:
        return {
            "problem": self.problem.state(self.core),
            "population": core_to_dict(self.core, self.problem.encode_state),
            "schedule_rng": self.schedule_rng.bit_generator.state,
            "schedule": model_state(self.core),
        }

    @classmethod
    def from_checkpoint(cls, path: Path, fitness: Any = None) -> Run:
        """The run `path` holds; `fitness` (a function or task object) scores it in place of
        what its config names (`rtneat.resume`)."""
        data = read_checkpoint(path)
        task_data = data["config"].get("task", {})  # (read_checkpoint validated the config)
        if fitness is None and task_data.get("type") == "python" and not task_data.get("fitness"):
            raise ConfigError(
                f"{path}: the run was scored by a function an import cannot find by name (its "
                f"task.fitness is empty): continue it from Python, rtneat.resume("
                f"{str(path.parent)!r}, fitness=...), with that function"
            )
        with refused_as_corrupt(path):
            config = config_from_dict(with_added_keys(data["config"]))
            task = None if fitness is None else as_task(fitness, config)
            run = cls(config, int(data["seed"]), path.parent, task=task, fresh=False)
            problem = run.problem
            core = problem.load_state(run.core, data["problem"])
            core = load_core(core, data["population"], problem.put)
            core = with_model(core, data.get("schedule", {}))
            run.schedule_rng.bit_generator.state = data["schedule_rng"]
            run._best[0] = float(data["best_fitness"])
            core = put_best(core, data["best_genome"], problem.put)
            run.core = core
            if run.loop is not None:
                run.loop.restore(getattr(problem, "scores", None), core)
            run._load_shared(data)
            run._load_own(data)
        run._trim_metrics()
        return run

    def _load_own(self, data: dict[str, Any]) -> None:
        """What a subclass keeps in the checkpoint beside the core (`_own_state`)."""

    def _trim_metrics(self) -> None:
        """The last metrics row may sit off the every-N grid (the end of a run); a continued run
        would not have written it, so drop it to keep resumed files equal to straight runs."""
        every = self.config.run.metrics_every
        if self.metrics and self.metrics[-1]["reproduction"] % every and len(self.metrics) > 1:
            if self.metrics[-1]["reproduction"] == self.reproductions and not self.solved:
                self.metrics.pop()


# -- generational NEAT (`run.algorithm = "neat"`) -------------------------------------------
# The same run directory, checkpoints and best genome as `Run`; the compiled loop is
# `tasks.generational.evolve_generations`. The budget `run.reproductions` counts births, as for
# rtNEAT: a generation is |P| of them, and a run makes the whole generations that fit within it
# (⌊budget / |P|⌋ from the start). `metrics.csv` has one row a generation, with a `generation`
# column after `reproduction`.

GENERATION_METRICS_FIELDS = (METRICS_FIELDS[0], "generation", *METRICS_FIELDS[1:])
STEP_BIRTHS = 250  # a step makes generations of at least this many births in all (or one)


def generational_checkpoint(path: Path) -> bool:
    """Whether the run checkpoint at `path` is a generational run's (its config says)."""
    data = load_checkpoint(path)
    run = data.get("config", {}).get("run", {}) if isinstance(data, dict) else {}
    return isinstance(run, dict) and run.get("algorithm") == "neat"


class GenerationalRun(Run):
    """Generational NEAT on the core (`evolution.generation`): `advance()` evolves whole
    generations (see above)."""

    metrics_fields = GENERATION_METRICS_FIELDS

    def __init__(self, config: Config, seed: int, out_dir: Path | None, *,
                 task: SteadyTask | None = None, fresh: bool = True) -> None:  # fmt: skip
        super().__init__(config, seed, out_dir, task=task, fresh=fresh)
        self.core = with_nursery(self.core)
        self.lineage = new_lineage(config, self.core)
        self._breed_call = Compiled(breed_generation)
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
        if self.loop is not None:
            try:
                self._evolve_scored_in_python(until, log, passes)
            except BaseException:
                self.consistent = False  # a generation is unscored: never checkpoint this state
                raise
            self.metrics.extend(self._numbered(metrics_rows(log)))
            return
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
            raise InvalidGenomeError("the core bred a genome it cannot score")
        self.metrics.extend(self._numbered(metrics_rows(log)))

    def _evolve_scored_in_python(self, until: int, log: Any, passes: int) -> None:
        """Generations of a task scored in Python: the core breeds one, the task scores its |P|
        networks as one batch (`evaluate_batch`: a Gymnasium task's workers play them), then
        the schedule runs once and the agents it mutated are scored again."""
        loop = self.loop
        assert loop is not None
        loop.grow = self._grown
        while (self.reproductions + self.size <= until and not self._best[0] >= self.stop_fitness
               and not loop.halt):  # fmt: skip
            while not self._breed_call(self.core, self.lineage, passes):
                self._grown(self.core)
            loop.score(self.core, list(range(self.size)), self._best)
            if passes:
                self.core = loop.schedule(self.core, passes, self._best)
            loop.record(self.core, log)

    def _grown(self, core: Any) -> Any:
        """The stores grown, the lineage fitted to them (the loop's `grow`)."""
        self.core = self.problem.grow(core)
        self.lineage = fit_lineage(self.lineage, self.core)
        self._breed_call.retype()
        return self.core

    def _record(self) -> None:
        log = new_metrics_log(1)
        if self.loop is not None:
            self.loop.record(self.core, log)
        else:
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
        from rtneat.tasks.realtime import prepare_population

        prepare_population(config)  # what a real-time run calls (no env is made)
    stand_in = None
    if config.task.type in PYTHON_FITNESS_TASKS:
        small = small.replace(
            task=TaskConfig(type="python", inputs=1, outputs=1),
            evaluation=EvaluationConfig(),  # (the same compiled code for any batch)
            population=dataclasses.replace(small.population, min_lifetime=1.0),
        )
        stand_in = FunctionTask(lambda network: 0.5, 1, 1)
    if config.run.algorithm == "neat":  # two generations of the four
        GenerationalRun(small, 0, None, task=stand_in).advance(8)
        return
    Run(small, 0, None, task=stand_in).advance(3)


def open_run(config: Config, seed: int, out_dir: Path | None = None,
             task: SteadyTask | None = None) -> AnyRun:  # fmt: skip
    """A new run of `config`: steady state (`Run`), or a Gymnasium task in real time."""
    if config.task.type == "gymnasium" and config.task.mode == "realtime":
        from rtneat.experiments.gym_realtime import RealtimeGymRun

        return RealtimeGymRun(config, seed, out_dir)
    if config.run.algorithm == "neat":
        return GenerationalRun(config, seed, out_dir, task=task)
    return Run(config, seed, out_dir, task=task)


def load_run(path: Path, fitness: Any = None) -> AnyRun:
    """The run a checkpoint holds, of whichever kind, ready to continue; `fitness` scores a
    steady-state run in place of what its config names."""
    from rtneat.experiments.gym_realtime import RealtimeGymRun, realtime_checkpoint

    if realtime_checkpoint(path):
        if fitness is not None:
            raise ConfigError(f"{path}: a real-time Gymnasium run, scored by its env: no fitness")
        return RealtimeGymRun.from_checkpoint(path)
    if generational_checkpoint(path):
        return GenerationalRun.from_checkpoint(path, fitness)
    return Run.from_checkpoint(path, fitness)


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
        saved_at: list[int] = []  # the reproductions of the checkpoints written in `out_dir`

        def checkpoint() -> None:
            run.write_checkpoint()
            run.out_dir = directory.commit()
            saved_at.append(run.reproductions)

        try:
            run.write_config()
            run.write_checkpoint()
            run.advance(config.run.reproductions, reporter, on_checkpoint=checkpoint)
        except KeyboardInterrupt:
            if directory.staging is not None:
                raise EarlierRunKept from None
            run.save_interrupted()  # what was done is saved and resumable
            raise
        except Exception as exc:
            if not saved_at:  # nothing but the initial state: the config and seed remake it
                if directory.staging is None and directory.created:
                    directory.discard()
                raise
            # Work is saved: never removed by a failure, and the error says how to continue.
            raise _with_resume_hint(exc, out_dir, saved_at[-1]) from exc
        run.write_outputs()
        run.out_dir = directory.commit()
    return run


def _with_resume_hint(exc: Exception, out_dir: Path, reproductions: int) -> Exception:
    """`exc` (an RtneatError: the same kind, so one line still) saying where the run is kept."""
    hint = (
        f"{out_dir} keeps the checkpoint of reproduction {reproductions}; "
        f"continue: rtneat resume {out_dir}"
    )
    if isinstance(exc, RtneatError):
        try:
            return type(exc)(f"{exc}; {hint}")
        except TypeError:  # a subclass built from other arguments
            pass
    exc.add_note(hint)
    return exc
