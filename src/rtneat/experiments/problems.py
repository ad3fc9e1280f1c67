"""What a run evolves and how it scores it: the one place that ties config tasks to the core.

A `Problem` builds the population's core from the config (initial genomes drawn from the run's
init stream), names the compiled task that scores a genome (`tasks.steady_state.score`), and
converts its genomes to and from their JSON form for checkpoints and `best.json`. A Python
task (`tasks.python`: the user's function, or a task object such as an environment's) gives
the problem its network shape, its own state for checkpoints and summary fields.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from rtneat.config import MAX_TASK_WIDTH, Config
from rtneat.errors import ConfigError
from rtneat.evolution.state import (
    build_core,
    build_vector_core,
    grow,
    registry_state,
    with_registry,
)
from rtneat.evolution.vector_agents import point_to_dict, put_point
from rtneat.genome.genome import first_hidden_id, initial_genome, validate_genome
from rtneat.genome.innovation import new_registry
from rtneat.genome.store import get_genome, put_genome
from rtneat.io.jsonio import genome_from_dict, genome_to_dict, row_to_columns
from rtneat.tasks.batch_loop import BatchLoop
from rtneat.tasks.python import Evaluator, SteadyTask
from rtneat.tasks.registry import STEADY_TASKS
from rtneat.tasks.truth_table import Table, TruthTable
from rtneat.tasks.vector_agents import Circle


class Problem(Protocol):
    task: Any  # the compiled task `score` takes (a NamedTuple)

    def build(self, init: np.random.Generator, evolution: np.random.Generator,
              schedule: np.random.Generator) -> Any: ...  # fmt: skip

    def grow(self, core: Any) -> Any: ...

    def encode(self, store: Any, row: int) -> dict[str, Any]: ...

    def encode_state(self, store: Any, row: int) -> dict[str, Any]:
        """A row as checkpoints hold it (`put` reads it back, as it reads `encode`'s)."""
        ...

    def put(self, store: Any, row: int, data: dict[str, Any]) -> Any: ...

    def check_row(self, store: Any, row: int) -> None: ...

    def state(self, core: Any) -> dict[str, Any]: ...

    def load_state(self, core: Any, data: dict[str, Any]) -> Any: ...

    def watch(self, interrupted: Callable[[], bool]) -> None:
        """Before compiled calls: a Ctrl-C seen while Python code scores stops the loop."""

    def solved(self) -> bool:
        """Whether the task itself says the run is solved (beside `run.stop_fitness`)."""

    def summary_fields(self) -> dict[str, Any]:
        """Fields the task adds to `summary.json`."""


class CompiledTask:
    """The hooks of a task scored in compiled code: nothing to watch, record or add."""

    def watch(self, interrupted: Callable[[], bool]) -> None:
        pass

    def solved(self) -> bool:
        return False

    def summary_fields(self) -> dict[str, Any]:
        return {}


class NetworkProblem(CompiledTask):
    """NEAT networks with `num_inputs` inputs and `num_outputs` outputs, scored by `task`."""

    task: Any
    num_inputs: int
    num_outputs: int

    def __init__(self, config: Config) -> None:
        self.config = config
        self.mode = config.network.mode

    def build(self, init: np.random.Generator, evolution: np.random.Generator,
              schedule: np.random.Generator) -> Any:  # fmt: skip
        c, net = self.config, self.config.network
        registry = new_registry(first_hidden_id(self.num_inputs, self.num_outputs))
        genomes = [
            initial_genome(
                self.num_inputs,
                self.num_outputs,
                registry,
                init,
                connected=c.population.initial_connections == "full",
                weight_dev=c.population.initial_weight_dev,
                weight_distribution=c.population.initial_weight_distribution,
                weight_bound=c.mutation.weight_bound,
                activation=net.activation,
                response=net.response,
                mode=net.mode,
            )
            for _ in range(c.population.size)
        ]
        return build_core(
            c, genomes, registry, evolution, schedule, min_lifetime=c.population.min_lifetime
        )

    def grow(self, core: Any) -> Any:
        return grow(core)

    def encode(self, store: Any, row: int) -> dict[str, Any]:
        return genome_to_dict(get_genome(store, row, self.mode))

    def encode_state(self, store: Any, row: int) -> dict[str, Any]:
        return row_to_columns(store, row, self.mode)

    def put(self, store: Any, row: int, data: dict[str, Any]) -> Any:
        return put_genome(store, row, genome_from_dict(data))

    def check_row(self, store: Any, row: int) -> None:
        validate_genome(get_genome(store, row, self.mode))

    def state(self, core: Any) -> dict[str, Any]:
        return {"registry": registry_state(core)}

    def load_state(self, core: Any, data: dict[str, Any]) -> Any:
        return with_registry(core, data["registry"])


class TruthTableProblem(NetworkProblem):
    """NEAT networks scored on a truth table (thesis §4.6, §5.1)."""

    def __init__(self, config: Config) -> None:
        super().__init__(config)
        truth = TruthTable.from_rows(config.task.inputs, config.task.outputs)  # type: ignore[arg-type]
        self.task = Table(truth.inputs, truth.outputs)
        self.num_inputs, self.num_outputs = truth.num_inputs, truth.num_outputs


class PythonProblem(NetworkProblem):
    """NEAT networks scored by a task in Python (`tasks.python`): each child's network is
    evaluated by calling back from the compiled loop."""

    def __init__(self, config: Config, task: SteadyTask) -> None:
        super().__init__(config)
        self.steady_task = task
        self.num_inputs, self.num_outputs = int(task.inputs), int(task.outputs)
        for key, count in (("inputs", self.num_inputs), ("outputs", self.num_outputs)):
            if not 1 <= count <= MAX_TASK_WIDTH:
                raise ConfigError(
                    f"task.{key}: the task's networks would have {count} {key}; allowed: 1 to "
                    f"{MAX_TASK_WIDTH}"
                )
        self.evaluator = Evaluator(task, config.task, config.network.mode == "recurrent")
        generational = config.run.algorithm == "neat"  # a generation is one batch
        batch = config.population.size if generational else config.evaluation.batch
        rescore = 0 if generational else int(config.task.rescore)  # ("auto" resolved: an int)
        self.loop = BatchLoop(self.evaluator, config.population.size, batch, self.grow, rescore)
        self.task = None  # scored by the loop, not in compiled code

    def state(self, core: Any) -> dict[str, Any]:
        return {"registry": registry_state(core), "task": self.steady_task.state(),
                "scores": self.loop.state()}  # fmt: skip

    def load_state(self, core: Any, data: dict[str, Any]) -> Any:
        self.steady_task.load_state(data.get("task", {}))
        self.scores = data.get("scores")  # for `loop.restore`, once the population is back
        return with_registry(core, data["registry"])

    def watch(self, interrupted: Callable[[], bool]) -> None:
        self.evaluator.interrupted = interrupted
        self.loop.halt = False

    def solved(self) -> bool:
        return bool(self.steady_task.solved())

    def summary_fields(self) -> dict[str, Any]:
        return dict(self.steady_task.summary())


class VectorAgentProblem(CompiledTask):
    """Points evolved toward a circle's edge with adaptive jumps (thesis §4.1, fig. 16)."""

    def __init__(self, config: Config) -> None:
        if config.schedule.kind != "none":
            raise ConfigError(
                f"schedule.kind: {config.schedule.kind!r} mutates networks; vector agents take "
                '"none"'
            )
        self.config = config
        self.task = Circle(float(config.task.radius))

    def build(self, init: np.random.Generator, evolution: np.random.Generator,
              schedule: np.random.Generator) -> Any:  # fmt: skip
        r = self.config.task.spawn_range
        positions = np.array(
            [init.uniform(-r, r, size=2) for _ in range(self.config.population.size)]
        )
        return build_vector_core(self.config, positions, evolution, schedule)

    def grow(self, core: Any) -> Any:
        from rtneat.evolution.state import grow_species

        return grow_species(core)

    def encode(self, store: Any, row: int) -> dict[str, Any]:
        return point_to_dict(store, row)

    def encode_state(self, store: Any, row: int) -> dict[str, Any]:
        return point_to_dict(store, row)

    def put(self, store: Any, row: int, data: dict[str, Any]) -> Any:
        return put_point(store, row, data)

    def check_row(self, store: Any, row: int) -> None:
        assert np.all(np.isfinite(store.position[row])), f"row {row}: a point not finite"

    def state(self, core: Any) -> dict[str, Any]:
        return {}

    def load_state(self, core: Any, data: dict[str, Any]) -> Any:
        return core


def task_seeds(seed: int) -> np.random.SeedSequence:
    """A Python task's own stream: the run's fourth (the first three are `seed_streams`')."""
    return np.random.SeedSequence(seed).spawn(4)[3]


def check_task(config: Config) -> None:
    """Build the config's Python task once and drop it, so a fitness that cannot be imported
    (or an environment that cannot be made) is refused before any work."""
    if config.task.type in STEADY_TASKS:
        STEADY_TASKS[config.task.type](config, task_seeds(0))


def make_problem(config: Config, seed: int = 0, task: SteadyTask | None = None) -> Problem:
    """The problem of `config`'s task; `task` (a Python task object) replaces what the config
    names, for `rtneat.evolve`."""
    if task is not None:
        return PythonProblem(config, task)
    if config.task.type in STEADY_TASKS:
        return PythonProblem(config, STEADY_TASKS[config.task.type](config, task_seeds(seed)))
    if config.task.type == "vector_agents":
        return VectorAgentProblem(config)
    return TruthTableProblem(config)
