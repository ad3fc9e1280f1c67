"""The reference's problems: what a run evolves and how it scores it (plain Python)."""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from reference.fitness import python_table_fitness
from reference.innovation import InnovationRegistry
from reference.neat import NEATMutator
from reference.protocol import GenomeOps, NeatOps
from reference.vector_agents import VectorAgent, VectorOps
from rtneat.config import Config
from rtneat.genome.genome import Genome, first_hidden_id, initial_genome
from rtneat.io.jsonio import genome_from_dict, genome_to_dict
from rtneat.tasks.truth_table import TruthTable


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


class TruthTableProblem:
    """NEAT networks scored on a truth table (thesis §4.6, §5.1)."""

    def __init__(self, config: Config) -> None:
        self.config = config
        self.table = TruthTable.from_rows(config.task.inputs, config.task.outputs)
        net = config.network
        self.registry = InnovationRegistry(
            next_node=first_hidden_id(self.table.num_inputs, self.table.num_outputs)
        )
        self.mutator = NEATMutator(config.mutation, self.registry, net.activation, net.response)
        self.ops = NeatOps(config.speciation, self.mutator, config.mutation.weight_blend_factor)

    def initial_genomes(self, rng: np.random.Generator) -> list[Genome]:
        c, net = self.config, self.config.network
        return [
            initial_genome(
                self.table.num_inputs,
                self.table.num_outputs,
                self.registry,
                rng,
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

    def evaluate(self, genome: Genome) -> float:
        table = self.table
        return python_table_fitness(genome, table.inputs.T.tolist(), table.outputs.tolist())

    def encode(self, genome: Genome) -> dict[str, Any]:
        return genome_to_dict(genome)

    def decode(self, data: dict[str, Any]) -> Genome:
        return genome_from_dict(data)

    def size(self, genome: Genome) -> tuple[int, int]:
        return len(genome.nodes), sum(c.enabled for c in genome.connections.values())

    def state(self) -> dict[str, Any]:
        return {"registry": self.registry.to_dict()}

    def load_state(self, data: dict[str, Any]) -> None:
        restored = InnovationRegistry.from_dict(data["registry"])
        # The mutator holds the registry: update it in place rather than rebinding.
        self.registry.__dict__.update(restored.__dict__)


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
        x, y = genome.position.tolist()
        return 1.0 / (1.0 + abs(math.sqrt(x * x + y * y) - self.config.task.radius))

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
