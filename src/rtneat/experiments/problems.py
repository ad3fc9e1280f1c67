"""What a run evolves and how it scores it: the one place that ties config tasks to the core.

A `Problem` builds the population's core from the config (initial genomes drawn from the run's
init stream), names the compiled task that scores a genome (`tasks.steady_state.score`), and
converts its genomes to and from their JSON form for checkpoints and `best.json`.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from rtneat.config import Config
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
from rtneat.io.jsonio import genome_from_dict, genome_to_dict
from rtneat.tasks.truth_table import Table, TruthTable
from rtneat.tasks.vector_agents import Circle


class Problem(Protocol):
    task: Any  # the compiled task `score` takes (a NamedTuple)

    def build(self, init: np.random.Generator, evolution: np.random.Generator,
              schedule: np.random.Generator) -> Any: ...  # fmt: skip

    def grow(self, core: Any) -> Any: ...

    def encode(self, store: Any, row: int) -> dict[str, Any]: ...

    def put(self, store: Any, row: int, data: dict[str, Any]) -> Any: ...

    def check_row(self, store: Any, row: int) -> None: ...

    def state(self, core: Any) -> dict[str, Any]: ...

    def load_state(self, core: Any, data: dict[str, Any]) -> Any: ...


class TruthTableProblem:
    """NEAT networks scored on a truth table (thesis §4.6, §5.1)."""

    def __init__(self, config: Config) -> None:
        self.config = config
        truth = TruthTable.from_rows(config.task.inputs, config.task.outputs)
        self.task = Table(truth.inputs, truth.outputs)
        self.num_inputs, self.num_outputs = truth.num_inputs, truth.num_outputs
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

    def put(self, store: Any, row: int, data: dict[str, Any]) -> Any:
        return put_genome(store, row, genome_from_dict(data))

    def check_row(self, store: Any, row: int) -> None:
        validate_genome(get_genome(store, row, self.mode))

    def state(self, core: Any) -> dict[str, Any]:
        return {"registry": registry_state(core)}

    def load_state(self, core: Any, data: dict[str, Any]) -> Any:
        return with_registry(core, data["registry"])


class VectorAgentProblem:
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

    def put(self, store: Any, row: int, data: dict[str, Any]) -> Any:
        return put_point(store, row, data)

    def check_row(self, store: Any, row: int) -> None:
        assert np.all(np.isfinite(store.position[row])), f"row {row}: a point not finite"

    def state(self, core: Any) -> dict[str, Any]:
        return {}

    def load_state(self, core: Any, data: dict[str, Any]) -> Any:
        return core


def make_problem(config: Config) -> Problem:
    if config.task.type == "vector_agents":
        return VectorAgentProblem(config)
    return TruthTableProblem(config)
