"""Fitness of the thesis's vector agents (§4.1): closeness of a 2D point to a circle's edge."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def circle_edge_fitness(position: NDArray[np.float64], radius: float) -> float:
    """1 / (1 + |‖x‖ − r|): 1 on the circle of radius r around the origin, falling off with distance."""
    return 1.0 / (1.0 + abs(float(np.linalg.norm(position)) - radius))
