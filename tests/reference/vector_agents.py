"""The thesis's 2D vector agents (§4.1, figs. 15–16): the rtNEAT loop without networks.

An agent is a point; crossover blends two points, mutation jumps by a Gaussian step whose size
shrinks as fitness grows (explore when poor, exploit when good: fig. 16), and compatibility is
Euclidean distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray


class VectorAgent:
    __slots__ = ("position", "fitness")

    def __init__(self, position: NDArray[np.float64], fitness: float | None = None) -> None:
        self.position = position
        self.fitness = fitness

    def to_dict(self) -> dict[str, Any]:
        return {"position": self.position.tolist(), "fitness": self.fitness}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> VectorAgent:
        return cls(np.array(data["position"], dtype=np.float64), data["fitness"])


@dataclass
class VectorOps:
    """GenomeOps for vector agents; the jump σ falls linearly from jump_max at f=0 to jump_min at f=1."""

    jump_max: float
    jump_min: float
    blend: float = 0.5

    def distance(self, a: VectorAgent, b: VectorAgent) -> float:
        dx, dy = (a.position - b.position).tolist()
        return math.sqrt(dx * dx + dy * dy)

    def crossover(self, a: VectorAgent, b: VectorAgent, rng: np.random.Generator) -> VectorAgent:
        fa, fb = a.fitness or 0.0, b.fitness or 0.0
        fitter, other = (b, a) if fb > fa else (a, b)
        position = self.blend * fitter.position + (1 - self.blend) * other.position
        return VectorAgent(position, (fa + fb) / 2)  # inherited fitness sets the child's jump

    def mutate(self, agent: VectorAgent, rng: np.random.Generator) -> list[str]:
        f = min(max(agent.fitness or 0.0, 0.0), 1.0)
        sigma = self.jump_max + (self.jump_min - self.jump_max) * f
        agent.position = agent.position + rng.normal(0.0, sigma, size=agent.position.shape)
        return ["jump"]

    def copy(self, agent: VectorAgent) -> VectorAgent:
        return VectorAgent(agent.position.copy(), agent.fitness)
