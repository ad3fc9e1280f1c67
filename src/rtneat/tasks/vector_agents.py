"""Fitness of the thesis's vector agents (§4.1): closeness of a 2D point to a circle's edge."""

from __future__ import annotations

import math
from typing import NamedTuple

from rtneat.evolution.vector_agents import VectorCore
from rtneat.jit import jit
from rtneat.tasks.steady_state import halted, score, scored


class Circle(NamedTuple):
    """The circle of radius `radius` around the origin."""

    radius: float


@jit
def circle_edge_fitness(x: float, y: float, radius: float) -> float:
    """1 / (1 + |‖(x, y)‖ − r|): 1 on the circle, falling off with the distance to it."""
    return 1.0 / (1.0 + abs(math.sqrt(x * x + y * y) - radius))


@score.register(Circle)
@jit(inline=True)
def _score_circle(core: VectorCore, slot: int, circle: Circle) -> bool:
    value = circle_edge_fitness(core.pop.position[slot, 0], core.pop.position[slot, 1],
                                circle.radius)  # fmt: skip
    return scored(core, slot, value)


@halted.register(Circle)
@jit(inline=True)
def _circle_never_halts(task: Circle) -> bool:
    return False
