"""Tasks whose fitness is computed in Python: a user's function or task object, scored inside
the compiled steady-state loop (`tasks.steady_state.evolve`, one evaluation per birth).

The loop stays compiled. When it scores a child, `_score_python` lays the child's network out
from its store row (`network.layout`, compiled), then calls back into Python (numba's object
mode) only for the evaluation: `Evaluator` wraps the two arrays as a `Network`, calls the task's
`evaluate`, applies the config's fitness transform and checks the result.

The fitness rules, stated once (README "Use it from Python"): the loop needs a raw fitness that
is a finite number ≥ 0, since a parent species is chosen with probability F̄_k / ΣF̄ (thesis
eq. 12). A score that can be negative (most returns of an environment) goes through a
documented transform, `task.fitness_transform`: "offset" adds `task.fitness_offset`, "softplus"
maps every finite score to s·ln(1 + exp(score / s)) > 0 (monotone, ≈ score well above s). There
is never a silent clamp: a value that is still not finite or negative stops the run with a
`FitnessError` naming the slot and the value. So does a fitness that raises (chained to the
original exception); Ctrl-C during an evaluation stops the run after that replacement.
"""

from __future__ import annotations

import importlib
import itertools
import math
import numbers
import sys
import warnings
import weakref
from collections.abc import Callable
from contextlib import nullcontext
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from rtneat.config import MAX_FITNESS, Config, TaskConfig, task_shape
from rtneat.errors import ConfigError, FitnessError
from rtneat.evolution.core import Core
from rtneat.jit import jit, jit_enabled
from rtneat.network.network import Network, code_cyclic, row_code
from rtneat.structs import Struct, struct
from rtneat.tasks.steady_state import halted, score, scored

if jit_enabled():
    from numba import objmode
    from numba.core.errors import NumbaWarning

    # numba says an object-mode block holds the GIL despite nogil: it must, it runs Python.
    warnings.filterwarnings(
        "ignore", "Code running in object mode won't allow parallel", NumbaWarning
    )
else:  # plain Python: the "object mode" block is just Python

    def objmode(**types: str) -> Any:  # type: ignore[misc]
        return nullcontext()


@runtime_checkable
class SteadyTask(Protocol):
    """What scores a child in steady state: `evaluate(network) -> float` (the natural score,
    transformed and checked by rtneat). `Task` gives every other method a default."""

    inputs: int
    outputs: int

    def evaluate(self, network: Network) -> float: ...

    def solved(self) -> bool: ...

    def state(self) -> dict[str, Any]: ...

    def load_state(self, data: dict[str, Any]) -> None: ...

    def summary(self) -> dict[str, Any]: ...


class Task:
    """A base for task objects: subclass it and write `evaluate`.

    `solved()` is asked after every evaluation; True ends the run after that replacement and
    marks it solved (beside `run.stop_fitness`). `state()` / `load_state()` carry the task's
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
    """`transform_fitness` of every entry (the array itself under "none")."""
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
            'set task.fitness_transform ("offset" or "softplus")'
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


# -- the callback --------------------------------------------------------------------------


@struct
class PythonTask(Struct):
    """A Python task as compiled code sees it: the key of its `Evaluator` and a flag the
    evaluator raises to stop the loop after the replacement in progress."""

    handle: np.ndarray  # int64[1]
    halt: np.ndarray  # bool[1]


class FitnessInterrupted(KeyboardInterrupt):
    """A KeyboardInterrupt raised inside the user's fitness: the replacement it interrupted is
    unfinished, so the run's last checkpoint is the state to resume from."""


_EVALUATORS: dict[int, Evaluator] = {}
_HANDLES = itertools.count(1)


class Evaluator:
    """The Python side of a Python task's scoring: one per run, found by its handle."""

    def __init__(self, task: SteadyTask, config: TaskConfig, recurrent: bool) -> None:
        self.task = task
        self.config = config
        self.recurrent = recurrent
        self.error: BaseException | None = None
        self.interrupted: Callable[[], bool] = lambda: False
        self.evaluations = 0
        self.handle = next(_HANDLES)
        self.compiled = PythonTask(
            np.array([self.handle], dtype=np.int64), np.zeros(1, dtype=np.bool_)
        )
        _EVALUATORS[self.handle] = self

    def close(self) -> None:
        _EVALUATORS.pop(self.handle, None)

    def close_with(self, owner: object) -> None:
        """Unregister once `owner` (the run's problem) is garbage."""
        weakref.finalize(owner, self.close)

    def __call__(self, slot: int, ints: NDArray[np.int64], floats: NDArray[np.float64]) -> float:
        try:
            score = self.task.evaluate(Network._trusted(ints, floats, self.recurrent))
        except BaseException as exc:  # KeyboardInterrupt too: compiled code cannot raise it
            self.error = exc
            self.error_slot = slot
            return math.nan
        value = as_number(score)
        if value is None:
            self.error = FitnessError(
                f"slot {slot}: {self.name} returned {_shown(score)} ({type(score).__name__}), "
                "not a number (an int, a float or a numpy scalar)"
            )
            return math.nan
        raw = transform_fitness(self.config, value)
        problem = fitness_problem(self.config, slot, value, raw)
        if problem is not None:
            self.error = FitnessError(f"{problem} (from {self.name})")
            return math.nan
        self.evaluations += 1
        if self.task.solved() or self.interrupted():
            self.compiled.halt[0] = True
        return raw

    @property
    def name(self) -> str:
        return str(getattr(self.task, "name", type(self.task).__name__))

    def raise_error(self) -> None:
        """Raise what stopped the last scoring (the loop found a NaN fitness), if anything."""
        error, self.error = self.error, None
        if error is None:
            return
        if isinstance(error, KeyboardInterrupt):
            raise FitnessInterrupted() from None
        if isinstance(error, FitnessError):
            raise error
        raise FitnessError(
            f"slot {self.error_slot}: {self.name} raised {type(error).__name__}: {error}"
        ) from error


def call_evaluator(handle: int, slot: int, ints: NDArray[np.int64],
                   floats: NDArray[np.float64]) -> float:  # fmt: skip
    return _EVALUATORS[int(handle)](int(slot), ints, floats)


@score.register(PythonTask)
@jit
def _score_python(core: Core, slot: int, task: PythonTask) -> bool:
    """The child's network from its row, evaluated in Python; False (NaN) when the evaluator
    recorded an error, or the row is a cyclic feed-forward genome (a bug upstream)."""
    ints, floats = row_code(core.pop, slot, core.params.recurrent)
    if code_cyclic(ints):
        return False
    handle = task.handle[0]
    with objmode(value="float64"):
        value = call_evaluator(handle, slot, ints, floats)
    return scored(core, slot, value)


@halted.register(PythonTask)
@jit(inline=True)
def _python_halted(task: PythonTask) -> bool:
    return task.halt[0]
