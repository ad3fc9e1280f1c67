"""Node and connection genes (thesis §2.8, §4.2). Immutable, so copying a genome is a dict copy."""

from __future__ import annotations

from enum import StrEnum
from typing import NamedTuple

ACTIVATIONS = ("sigmoid", "tanh", "identity", "relu", "gauss")


class NodeType(StrEnum):
    INPUT = "input"
    BIAS = "bias"
    OUTPUT = "output"
    HIDDEN = "hidden"


class NodeGene(NamedTuple):
    """A neuron: `act(response · Σ w·x)`-style slope lives in `response` (β of eq. 3 for sigmoid)."""

    id: int
    type: NodeType
    activation: str = "sigmoid"
    response: float = 1.0


class ConnectionGene(NamedTuple):
    """A weighted edge `in_node → out_node`, identified run-wide by its innovation number."""

    innovation: int
    in_node: int
    out_node: int
    weight: float
    enabled: bool = True
