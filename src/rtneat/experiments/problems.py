"""What a run evolves and how it scores it: the one place that ties tasks to genomes."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from rtneat.config import Config
from rtneat.evolution.protocol import GenomeOps, NeatOps
from rtneat.evolution.vector_agents import VectorAgent, VectorOps
from rtneat.genome.genome import Genome, first_hidden_id, initial_genome
from rtneat.genome.innovation import InnovationRegistry
from rtneat.io.jsonio import genome_from_dict, genome_to_dict
from rtneat.mutation.neat import NEATMutator
from rtneat.mutation.kernels import Registry
from rtneat.tasks.truth_table import Table, TruthTable
from rtneat.tasks.vector_agents import circle_edge_fitness


class Problem(Protocol):
    @property
    def ops(self) -> GenomeOps[Any]: ...

    def initial_genomes(self, rng: np.random.Generator) -> list[Any]: ...

    def evaluate(self, genome: Any) -> float: ...

    def encode(self, genome: Any) -> dict[str, Any]: ...

    def decode(self, data: dict[str, Any]) -> Any: ...

    def size(self, genome: Any) -> tuple[int | str, int | str]: ...

    def state(self) -> dict[str, Any]: ...

    def load_state(self, data: dict[str, Any]) -> None: ...


class TruthTableTask:
    """NEAT networks scored on a truth table (thesis §4.6, §5.1)."""

    def __init__(self, config: Config) -> None:
        self.config = config
        truth = TruthTable.from_rows(config.task.inputs, config.task.outputs)
        self.table = Table(truth.inputs, truth.outputs)
        self.num_inputs, self.num_outputs = truth.num_inputs, truth.num_outputs
        self.first_hidden_id = first_hidden_id(self.num_inputs, self.num_outputs)

    def initial_genomes(self, registry: Registry, rng: np.random.Generator) -> list[Genome]:
        c, net = self.config, self.config.network
        return [
            initial_genome(
                self.num_inputs,
                self.num_outputs,
                registry,  # type: ignore[arg-type]
                rng,
                connected=c.population.initial_connections == "full",
                weight_dev=c.population.initial_weight_dev,
                activation=net.activation,
                response=net.response,
                mode=net.mode,
            )
            for _ in range(c.population.size)
        ]


class VectorAgentProblem:
    """Points evolved toward a circle's edge with adaptive jumps (thesis §4.1, fig. 16)."""

    def __init__(self, config: Config) -> None:
        self.config = config
        t = config.task
        self.ops = VectorOps(jump_max=t.jump_max, jump_min=t.jump_min)

    def initial_genomes(self, rng: np.random.Generator) -> list[VectorAgent]:
        r = self.config.task.spawn_range
        return [VectorAgent(rng.uniform(-r, r, size=2)) for _ in range(self.config.population.size)]

    def evaluate(self, genome: VectorAgent) -> float:
        return circle_edge_fitness(genome.position, self.config.task.radius)

    def encode(self, genome: VectorAgent) -> dict[str, Any]:
        return genome.to_dict()

    def decode(self, data: dict[str, Any]) -> VectorAgent:
        return VectorAgent.from_dict(data)

    def size(self, genome: VectorAgent) -> tuple[str, str]:
        return "", ""

    def state(self) -> dict[str, Any]:
        return {}

    def load_state(self, data: dict[str, Any]) -> None:
        pass


def make_problem(config: Config) -> Problem:
    if config.task.type == "vector_agents":
        return VectorAgentProblem(config)
    return TruthTableProblem(config)
