"""The Python API's functions (`rtneat.load_config`, `rtneat.evolve`, `rtneat.run`): each is the
command line's own path (`experiments.runner`), so a run started from Python writes and
resumes exactly as `rtneat run` does."""

from __future__ import annotations

import dataclasses
import sys
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rtneat.config import MAX_COUNT, PYTHON_FITNESS_TASKS, Config, TaskConfig, validate
from rtneat.errors import CheckpointError, ConfigError, ConfigWarning
from rtneat.experiments.compiling import compile_kinds, prepare
from rtneat.experiments.runner import AnyRun, Reporter, run_experiment
from rtneat.io.jsonio import Genome, genome_from_dict
from rtneat.network.network import Network
from rtneat.tasks.python import FunctionTask, SteadyTask, as_task, function_name
from rtneat.tasks.registry import STEADY_TASKS


@dataclass(frozen=True)
class Result:
    """A finished run: the best genome ever seen and its raw fitness, whether the run is
    solved, the reproductions done, the metrics rows (`metrics.csv`'s, as dicts), the
    directory written (None without `out=`) and `summary.json`'s fields."""

    best: Genome
    best_fitness: float
    solved: bool
    reproductions: int
    metrics: list[dict[str, Any]]
    out_dir: Path | None
    summary: dict[str, Any]


def load_config(name_or_path: str | Path, overrides: Mapping[str, Any] | None = None) -> Config:
    """A shipped experiment (by name, see `rtneat list`) or a TOML file, with `overrides`
    ({"section.key": value}) applied, validated once: a bad key or value raises the
    command line's `ConfigError`, naming the key, the value and what is allowed."""
    from rtneat.experiments.registry import load_experiment

    if overrides is not None and not isinstance(overrides, Mapping):
        raise ConfigError(
            f'overrides: {type(overrides).__name__} is not a mapping of "section.key": value'
        )
    return load_experiment(str(name_or_path), values=overrides or {})


def evolve(
    config: Config,
    fitness: Callable[[Network], float] | SteadyTask,
    *,
    seed: int = 0,
    out: str | Path | None = None,
    progress: bool = True,
    overwrite: bool = False,
) -> Result:
    """Evolve networks for `fitness` in steady state: one evaluation per birth (thesis §5.1).

    `fitness(network) -> float` scores a child; `network.activate(rows)` maps `(n, inputs)`
    to `(n, outputs)`. The network's shape comes from the config's task: `task.inputs` and
    `task.outputs` (counts) of a python task, or a truth table's widths; a task object
    (`rtneat.Task`) gives its own. Fitness must be a finite number ≥ 0, after the config's
    `task.fitness_transform`; a value that is not, or a fitness that raises, stops the run
    with `FitnessError`. With `out=`, the run directory of `rtneat run` is written (resume it
    with `rtneat resume OUT` when `fitness` is importable by its name).
    """
    check_seed(seed)
    task = _task_for(config, fitness)
    config = _as_python_config(config, task, fitness)
    if out is not None and config.task.type == "python" and not config.task.fitness:
        warnings.warn(
            f"{_name_of(task, fitness)} cannot be imported by its name (a lambda, a nested "
            "function, one of __main__, or a task object), so `rtneat resume` cannot continue "
            f"this run: continue it with rtneat.resume({str(out)!r}, fitness=...)",
            ConfigWarning,
            stacklevel=2,
        )
    prepare(config)
    reporter = _reporter(config, seed, progress)
    target = None if out is None else Path(out)
    run = run_experiment(config, seed, target, reporter, overwrite=overwrite, task=task)
    return _result(run, target)


def resume(out: str | Path, fitness: Callable[[Network], float] | SteadyTask | None = None, *,
           reproductions: int | None = None, progress: bool = False) -> Result:  # fmt: skip
    """Continue the run in `out` from its checkpoint exactly as `rtneat resume` does, to
    `reproductions` (a new total budget) or the config's. `fitness` scores it when its config
    names no function an import finds (a lambda, a task object): give the one it began with."""
    from rtneat.config import check_min_lifetime
    from rtneat.experiments.runner import load_run
    from rtneat.io.rundir import locked

    directory = Path(out)
    if not (directory / "checkpoint.json").is_file():
        raise CheckpointError(f"{directory / 'checkpoint.json'}: no checkpoint to resume")
    if reproductions is not None:
        check_seed(reproductions, "reproductions")
    with locked(directory):
        run = load_run(directory / "checkpoint.json", fitness)
        budget = run.config.run.reproductions if reproductions is None else reproductions
        if budget < run.reproductions:
            raise ConfigError(
                f"reproductions: {budget} is below the {run.reproductions} already done"
            )
        check_min_lifetime(run.config, budget)
        prepare(run.config)
        try:
            run.advance(budget, _reporter(run.config, run.seed, progress),
                        on_checkpoint=run.write_checkpoint)  # fmt: skip
        except KeyboardInterrupt:
            run.save_interrupted()
            raise
        run.write_outputs()
    return _result(run, directory)


def check_seed(value: Any, key: str = "seed") -> None:
    """A seed (or count) a checkpoint can hold and `resume` accepts: an int in [0, 2**62]."""
    ok = isinstance(value, int | np.integer) and not isinstance(value, bool)
    if not ok or not 0 <= value <= MAX_COUNT:
        raise ConfigError(f"{key}: {value!r} is not an integer in [0, 2**62]")


def _name_of(task: SteadyTask, fitness: Any) -> str:
    return function_name(fitness) if isinstance(task, FunctionTask) else type(task).__name__


def run(config: Config, *, seed: int = 0, out: str | Path | None = None,
        progress: bool = False, overwrite: bool = False) -> Result:  # fmt: skip
    """Run the config's own task to its budget or stop fitness, exactly as `rtneat run` does
    (a truth table, the vector agents, or a python task whose `task.fitness` names an
    importable function)."""
    check_seed(seed)
    validate(config)
    if config.task.type == "game":
        raise ConfigError(
            f"task.type: 'game' runs in real time: use `rtneat game {config.experiment.name}` "
            "or rtneat.Population"
        )
    target = None if out is None else Path(out)
    prepare(config)
    reporter = _reporter(config, seed, progress)
    return _result(run_experiment(config, seed, target, reporter, overwrite=overwrite), target)


def compile(kinds: Sequence[str] | None = None) -> list[str]:  # noqa: A001 - the API's name
    """Compile the core ahead of any run for `kinds` of run (`rtneat compile --help` lists them;
    all by default), so that later runs load it from the cache; says so on stderr. Returns the
    kinds prepared."""
    return compile_kinds(kinds)


def _task_for(config: Config, fitness: Any) -> SteadyTask:
    validate(config)
    if config.task.type == "gymnasium" and not hasattr(fitness, "evaluate"):
        raise ConfigError(
            f"task.type: 'gymnasium' ({config.task.env_id}) scores networks with its env, and "
            "its spaces give their shape: run it with rtneat.run(config); to score with your "
            'own fitness use task.type = "python" with task.inputs and task.outputs'
        )
    if config.task.type not in PYTHON_FITNESS_TASKS | {"truth_table"} and not hasattr(
        fitness, "evaluate"
    ):
        raise ConfigError(
            f"task.type: {config.task.type!r}; rtneat.evolve scores networks with your fitness: "
            'use task.type = "python" with task.inputs and task.outputs (or a truth table, '
            "whose widths give the network's shape)"
        )
    return as_task(fitness, config)


def _as_python_config(config: Config, task: SteadyTask, fitness: Any) -> Config:
    """The config as it runs: a python task of the network's shape, `task.fitness` naming the
    function when an import finds it by that name (so `config.toml` says what scored the run
    and `rtneat resume` can continue it)."""
    if config.task.type in STEADY_TASKS and config.task.type != "python":
        return config  # a task type of its own (Gymnasium's): the config names it already
    name = function_name(fitness) if isinstance(task, FunctionTask) else ""
    base = config.task if config.task.type == "python" else TaskConfig()
    task_config = dataclasses.replace(
        base,
        type="python",
        inputs=int(task.inputs),
        outputs=int(task.outputs),
        fitness=name if _importable(name, fitness) else "",
    )
    return config.replace(task=task_config)


def _importable(name: str, fitness: Any) -> bool:
    """Whether importing `name` (`module:qualname`) gives `fitness` back: not a lambda, a
    function defined inside another, or one of `__main__` (a script, a notebook)."""
    module_name, _, qualname = name.partition(":")
    module = sys.modules.get(module_name)
    if module is None or module_name == "__main__" or getattr(module, "__spec__", None) is None:
        return False
    target: Any = module
    for part in qualname.split("."):
        target = getattr(target, part, None)
    return target is fitness


def _reporter(config: Config, seed: int, progress: bool) -> Reporter | None:
    if not progress:
        return None
    from rtneat.experiments.progress import ProgressReporter

    return ProgressReporter(f"{config.experiment.name} seed {seed}", quiet=False)


def _result(run: AnyRun, out_dir: Path | None) -> Result:
    summary = dataclasses.asdict(run.summary()) | run.summary_fields()
    return Result(
        best=genome_from_dict(run.best_genome),
        best_fitness=run.best_fitness,
        solved=run.solved,
        reproductions=run.reproductions,
        metrics=list(run.metrics),
        out_dir=out_dir,
        summary=summary,
    )
