"""Tasks whose fitness is computed in Python: a user's function or task object, scored by
the steady loop of `tasks.batch_loop` (the core breeds in compiled code, Python scores).

`Evaluator` wraps each child's two code arrays as a `Network`, calls the task's `evaluate` (or
`evaluate_batch` for a batch at once), and checks the result; the loop applies the config's
fitness transform.

The fitness rules, stated once (README "Use it from Python"): the loop needs a raw fitness that
is a finite number ≥ 0, since a parent species is chosen with probability F̄_k / ΣF̄ (thesis
eq. 12). A score that can be negative (most returns of an environment) goes through a
documented transform, `task.fitness_transform`: "rank" makes each agent's raw fitness its rank
in the population over |P| (recomputed after every batch; eq. 12 then means the same at any
reward scale or sign: the Gymnasium tasks' default), "offset" adds `task.fitness_offset`,
"softplus" maps every finite score to s·ln(1 + exp(score / s)) > 0 (monotone, ≈ score well
above s). What is printed and written is the score itself, never its transform. There is never
a silent clamp: a value that is still not finite or negative stops the run with a
`FitnessError` naming the slot and the value. So does a fitness that raises (chained to the
original exception); Ctrl-C during an evaluation stops the run after that batch.
"""

from __future__ import annotations

import importlib
import math
import numbers
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from rtneat.config import MAX_FITNESS, Config, TaskConfig, task_shape
from rtneat.errors import ConfigError, FitnessError, RtneatError
from rtneat.network.network import Network


@runtime_checkable
class SteadyTask(Protocol):
    """What scores a child in steady state: `evaluate(network) -> float` (the natural score,
    transformed and checked by rtneat); a task may also have `evaluate_batch(networks) ->
    scores`, which then scores each batch at once. `Task` gives every other method a default."""

    inputs: int
    outputs: int

    def evaluate(self, network: Network) -> float: ...

    def solved(self) -> bool: ...

    def state(self) -> dict[str, Any]: ...

    def load_state(self, data: dict[str, Any]) -> None: ...

    def summary(self) -> dict[str, Any]: ...


class Task:
    """A base for task objects: subclass it and write `evaluate` (and, to score a batch of
    networks at once, `evaluate_batch(networks) -> list of scores`).

    `solved()` is asked after every batch; True ends the run after that batch and marks it
    solved (beside `run.stop_fitness`). `state()` / `load_state()` carry the task's
    own state (a seeded Generator's `bit_generator.state`, say) through checkpoints, as JSON.
    `summary()` adds fields to `summary.json`.
    """

    name = "task"

    def __init__(self, inputs: int, outputs: int) -> None:
        self.inputs = inputs
        self.outputs = outputs

    def evaluate(self, network: Network) -> float:
        raise NotImplementedError

    def solved(self) -> bool:
        return False

    def state(self) -> dict[str, Any]:
        return {}

    def load_state(self, data: dict[str, Any]) -> None:
        pass

    def summary(self) -> dict[str, Any]:
        return {}


class FunctionTask(Task):
    """A plain function `fitness(network) -> float` as a task."""

    def __init__(self, function: Callable[[Network], float], inputs: int, outputs: int,
                 name: str = "") -> None:  # fmt: skip
        super().__init__(inputs, outputs)
        self.function = function
        self.name = name or function_name(function)

    def evaluate(self, network: Network) -> float:
        return self.function(network)


def function_name(function: Any) -> str:
    """`module:qualname` of a function (what `task.fitness` names)."""
    module = getattr(function, "__module__", None) or "?"
    return f"{module}:{getattr(function, '__qualname__', type(function).__name__)}"


def load_function(spec: str) -> Callable[[Network], float]:
    """The function `task.fitness` names (`package.module:function`), imported with the
    current directory on the path (as `python -m` has it); ConfigError if it cannot be."""
    if not spec:
        raise ConfigError(
            'task.fitness: a python task names its fitness function, "package.module:function"'
        )
    module_name, _, qualname = spec.partition(":")
    cwd = str(Path.cwd())
    if cwd not in sys.path and "" not in sys.path:
        sys.path.insert(0, cwd)
    try:
        target: Any = importlib.import_module(module_name)
    except Exception as exc:  # the user's module: anything can go wrong while importing it
        detail = f"{type(exc).__name__}: {exc}"
        raise ConfigError(
            f"task.fitness: {spec!r}: cannot import {module_name} ({detail})"
        ) from exc
    for part in qualname.split("."):
        if not hasattr(target, part):
            raise ConfigError(f"task.fitness: {spec!r}: {module_name} has no {qualname!r}")
        target = getattr(target, part)
    if not callable(target):
        raise ConfigError(f"task.fitness: {spec!r} is a {type(target).__name__}, not a function")
    return target


def function_task(config: Config, seeds: np.random.SeedSequence) -> SteadyTask:
    """`[task] type = "python"`: the function `task.fitness` names."""
    inputs, outputs = task_shape(config.task)
    return FunctionTask(load_function(config.task.fitness), inputs, outputs, config.task.fitness)


def as_task(fitness: Any, config: Config) -> SteadyTask:
    """A task object from what a caller of `rtneat.evolve` gives: a task, or a function of a
    network (whose inputs and outputs the config's task gives)."""
    if isinstance(fitness, SteadyTask):
        return fitness
    if hasattr(fitness, "evaluate"):
        missing = [m for m in ("inputs", "outputs", "solved", "state", "load_state", "summary")
                   if not hasattr(fitness, m)]  # fmt: skip
        raise TypeError(
            f"{type(fitness).__name__} has evaluate() but not {', '.join(missing)}: subclass "
            "rtneat.Task, which gives the rest"
        )
    if not callable(fitness):
        raise TypeError(
            f"fitness must be a function of a network or a task object, not {type(fitness).__name__}"
        )
    inputs, outputs = task_shape(config.task)
    return FunctionTask(fitness, inputs, outputs)


# -- the rules -----------------------------------------------------------------------------


def transform_fitness(task: TaskConfig, score: float) -> float:
    """The raw fitness of a natural score under `task.fitness_transform`."""
    if task.fitness_transform == "offset":
        return score + task.fitness_offset
    if task.fitness_transform == "softplus":
        s = task.fitness_scale
        z = score / s
        return s * (z + math.log1p(math.exp(-z))) if z > 0 else s * math.log1p(math.exp(z))
    return score


def transform_array(task: TaskConfig, scores: NDArray[np.float64]) -> NDArray[np.float64]:
    """`transform_fitness` of every entry (the array itself under "none"); "rank" ranks the
    entries among themselves (`ranks`)."""
    if task.fitness_transform == "rank":
        return ranks(scores) if np.all(np.isfinite(scores)) else scores
    if task.fitness_transform == "offset":
        return scores + task.fitness_offset
    if task.fitness_transform == "softplus":
        s = task.fitness_scale
        return s * np.logaddexp(0.0, scores / s)
    return scores


def _rule(task: TaskConfig) -> str:
    if task.fitness_transform == "none":
        return (
            "raw fitness must be a finite number ≥ 0 (eq. 12); for scores that can be negative "
            'set task.fitness_transform ("rank", "offset" or "softplus")'
        )
    return f"raw fitness must be a finite number ≥ 0 (eq. 12) after task.fitness_transform = {task.fitness_transform!r}"  # noqa: E501


def as_number(score: Any) -> float | None:
    """A fitness as a float: a real number (int, float, a numpy integer or float scalar), or
    None. A bool is not a fitness (a test's outcome, rarely a score: return float(x) to mean
    0 or 1), nor a string however numeric; a `__float__` that raises gives None too."""
    if isinstance(score, bool | np.bool_) or not isinstance(score, numbers.Real):
        return None
    try:
        return float(score)
    except Exception:  # the caller's number type: anything can go wrong converting it
        return None


def _shown(value: Any) -> str:
    """`repr(value)`, short, and never the raising repr of a caller's object."""
    try:
        text = repr(value)
    except Exception:
        text = f"<{type(value).__name__} object>"
    return text if len(text) <= 80 else text[:77] + "..."


def fitness_problem(task: TaskConfig, slot: int, score: Any, raw: float) -> str | None:
    """Why a slot's score cannot be used, or None."""
    if not math.isfinite(score):
        return f"slot {slot}: fitness {score!r} is not a finite number; {_rule(task)}"
    shown = f"{score!r}" if task.fitness_transform == "none" else f"{score!r} (raw {raw!r})"
    if not raw >= 0.0:
        return f"slot {slot}: fitness {shown} is negative; {_rule(task)}"
    if not raw <= MAX_FITNESS:
        return (
            f"slot {slot}: fitness {shown} is above {MAX_FITNESS:g}, the most a raw fitness may "
            "be (so that sums and means over the population stay finite)"
        )
    return None


def check_scores(task: TaskConfig, scores: NDArray[np.float64]) -> NDArray[np.float64]:
    """The raw fitness of every slot's score, or FitnessError naming the first bad slot."""
    raw = transform_array(task, scores)
    with np.errstate(over="ignore"):  # a sum too large to be finite is refused just below
        total = np.sum(scores)
    if (
        np.isfinite(total)
        and 0.0 <= np.min(raw, initial=0.0) <= np.max(raw, initial=0.0) <= MAX_FITNESS
    ):
        return raw  # (reductions, no temporaries: a NaN or infinity makes the sum one)
    bad = ~(np.isfinite(scores) & (raw >= 0.0) & (raw <= MAX_FITNESS))
    if bad.any():
        slot = int(np.flatnonzero(bad)[0])
        message = fitness_problem(task, slot, float(scores[slot]), float(raw[slot]))
        raise FitnessError(message or f"slot {slot}: fitness not usable")
    return raw


# -- the evaluator --------------------------------------------------------------------------


class FitnessInterrupted(KeyboardInterrupt):
    """A KeyboardInterrupt raised inside the user's fitness: the batch it interrupted is
    unscored, so the run's last checkpoint is the state to resume from."""


def ranks(scores: NDArray[np.float64]) -> NDArray[np.float64]:
    """The "rank" transform of a population's scores: each one's rank among them over |P|,
    in (0, 1], the best 1, ties sharing their mean rank."""
    _, which, counts = np.unique(scores, return_inverse=True, return_counts=True)
    mean_rank = np.cumsum(counts) - (counts - 1) / 2  # of each distinct score, from 1
    return mean_rank[which] / scores.shape[0]


class Evaluator:
    """The Python side of a Python task's scoring (`tasks.batch_loop`): a batch of networks
    evaluated by the task, each score checked against the fitness rules."""

    def __init__(self, task: SteadyTask, config: TaskConfig, recurrent: bool) -> None:
        self.task = task
        self.config = config
        self.recurrent = recurrent
        self.interrupted: Callable[[], bool] = lambda: False
        self.evaluations = 0

    @property
    def name(self) -> str:
        return str(getattr(self.task, "name", type(self.task).__name__))

    def evaluate_batch(self, slots: list[int],
                       codes: list[tuple[NDArray[np.int64], NDArray[np.float64]]]) -> list[float]:  # fmt: skip
        """The natural scores of the slots' networks (each one's two code arrays): the task's
        `evaluate_batch(networks)` when it has one, else `evaluate(network)` one by one; a
        score that is not a finite number, or a fitness that raises, is a `FitnessError`
        naming the slot (Ctrl-C inside it: `FitnessInterrupted`)."""
        networks = [Network._trusted(ints, floats, self.recurrent) for ints, floats in codes]
        batch = getattr(self.task, "evaluate_batch", None)
        if batch is not None:
            scores = self._call(slots[0], batch, networks)
            if len(scores) != len(networks):
                raise FitnessError(
                    f"{self.name}.evaluate_batch returned {len(scores)} scores for "
                    f"{len(networks)} networks"
                )
        else:
            scores = [
                self._call(slot, self.task.evaluate, n)
                for slot, n in zip(slots, networks, strict=True)
            ]
        values = [self._checked(slot, score) for slot, score in zip(slots, scores, strict=True)]
        self.evaluations += len(values)
        return values

    def _call(self, slot: int, function: Callable[[Any], Any], argument: Any) -> Any:
        try:
            return function(argument)
        except KeyboardInterrupt:
            raise FitnessInterrupted() from None
        except RtneatError:  # rtneat's own one-line errors (a cluster gone, workers dead)
            raise
        except Exception as exc:  # the user's code: anything can go wrong in it
            raise FitnessError(
                f"slot {slot}: {self.name} raised {type(exc).__name__}: {exc}"
            ) from exc

    def _checked(self, slot: int, score: Any) -> float:
        value = as_number(score)
        if value is None:
            raise FitnessError(
                f"slot {slot}: {self.name} returned {_shown(score)} ({type(score).__name__}), "
                "not a number (an int, a float or a numpy scalar)"
            )
        if self.config.fitness_transform == "rank":
            raw = 1.0 if math.isfinite(value) else math.nan
        else:
            raw = transform_fitness(self.config, value)
        problem = fitness_problem(self.config, slot, value, raw)
        if problem is not None:
            raise FitnessError(f"{problem} (from {self.name})")
        return value

    def raw_fitness(self, natural: NDArray[np.float64], slots: list[int]) -> list[float] | None:
        """The slots' raw fitness from their natural scores; None under "rank", where every
        slot's raw fitness changes with each new score (`ranks` of all of them)."""
        if self.config.fitness_transform == "rank":
            return None
        return [transform_fitness(self.config, float(natural[slot])) for slot in slots]

    def kept(self, ints: NDArray[np.int64], floats: NDArray[np.float64], score: float) -> None:
        """The run's best genome changed: a task that verifies it at the end (a Gymnasium
        task's `keep_best`) is told its network and score."""
        keep = getattr(self.task, "keep_best", None)
        if keep is not None:
            keep((ints, floats), score)

    def halted(self) -> bool:
        """Whether the loop stops after this batch: the task is solved, or Ctrl-C was seen."""
        return bool(self.task.solved()) or self.interrupted()
