"""A genome compiled once into arrays, evaluated on a batch of input rows in one call (SPEC §1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rtneat.genome.genes import NodeType
from rtneat.genome.genome import Genome
from rtneat.network.activations import ACTIVATION_FUNCTIONS
from rtneat.network.kernels import RECURRENT_BOUND
from rtneat.network.program import evaluation_order


@dataclass(frozen=True)
class NodeEval:
    """One non-source node: where its value goes and which slots feed it."""

    slot: int
    activation: str
    response: float
    sources: NDArray[np.intp]  # slots read in the current step
    weights: NDArray[np.float64]
    back_sources: NDArray[np.intp]  # recurrent only: slots read from the previous step
    back_weights: NDArray[np.float64]


@dataclass(frozen=True)
class Phenotype:
    """The phenotype: slot 0..k-1 hold the inputs, slot k the bias, then the other nodes."""

    num_inputs: int
    output_slots: NDArray[np.intp]
    steps: tuple[NodeEval, ...]
    num_slots: int
    recurrent: bool

    def activate(
        self, inputs: NDArray[np.floating], state: NDArray[np.float64] | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """One step for a batch: `inputs[B, k]` → `(outputs[B, m], node values[B, slots])`.

        `state` is the previous step's node values (recurrent mode; zeros when None). In
        recurrent mode every value is kept within ±`kernels.RECURRENT_BOUND`, as in the kernel.
        """
        x = np.asarray(inputs, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.num_inputs:
            raise ValueError(f"expected inputs of shape (batch, {self.num_inputs}), got {x.shape}")
        values = np.zeros((x.shape[0], self.num_slots))
        values[:, : self.num_inputs] = x
        values[:, self.num_inputs] = 1.0
        previous = values if state is None else state
        for step in self.steps:
            total = values[:, step.sources] @ step.weights
            if self.recurrent and step.back_sources.size:
                total = total + previous[:, step.back_sources] @ step.back_weights
            value = ACTIVATION_FUNCTIONS[step.activation](step.response * total)
            if self.recurrent:  # state fed back through identity or relu nodes stays finite
                value = np.clip(value, -RECURRENT_BOUND, RECURRENT_BOUND)
            values[:, step.slot] = value
        return values[:, self.output_slots], values

    def evaluate(self, inputs: NDArray[np.floating]) -> NDArray[np.float64]:
        """Outputs for each row, every row its own episode (recurrent state starts at zero)."""
        x = np.asarray(inputs, dtype=np.float64)
        if self.recurrent:
            zeros = np.zeros((x.shape[0], self.num_slots))
            return self.activate(x, zeros)[0]
        return self.activate(x)[0]


def node_order(genome: Genome) -> tuple[list[int], set[int]]:
    """Evaluation order of all nodes and the innovations of the back edges
    (`program.evaluation_order`)."""
    connections = [
        (c.innovation, c.in_node, c.out_node, c.weight, c.enabled)
        for c in genome.connections.values()
    ]
    return evaluation_order(list(genome.nodes), connections, genome.mode == "recurrent")


def compile_genome(genome: Genome) -> Phenotype:
    """Compile once per birth: slot layout, evaluation order and per-node weight vectors."""
    inputs = genome.input_ids
    bias = next(n.id for n in genome.nodes.values() if n.type == NodeType.BIAS)
    order, back = node_order(genome)
    slot = {n: i for i, n in enumerate(inputs)}
    slot[bias] = len(inputs)
    for n in order:
        if n not in slot:
            slot[n] = len(slot)
    incoming: dict[int, list[tuple[int, float, bool]]] = {n: [] for n in genome.nodes}
    for c in genome.connections.values():
        if c.enabled:
            incoming[c.out_node].append((slot[c.in_node], c.weight, c.innovation in back))
    steps = []
    for n in order:
        node = genome.nodes[n]
        if node.type in (NodeType.INPUT, NodeType.BIAS):
            continue
        fwd = [(s, w) for s, w, is_back in incoming[n] if not is_back]
        bwd = [(s, w) for s, w, is_back in incoming[n] if is_back]
        steps.append(
            NodeEval(
                slot=slot[n],
                activation=node.activation,
                response=node.response,
                sources=np.array([s for s, _ in fwd], dtype=np.intp),
                weights=np.array([w for _, w in fwd], dtype=np.float64),
                back_sources=np.array([s for s, _ in bwd], dtype=np.intp),
                back_weights=np.array([w for _, w in bwd], dtype=np.float64),
            )
        )
    outputs = np.array([slot[n] for n in genome.output_ids], dtype=np.intp)
    return Phenotype(len(inputs), outputs, tuple(steps), len(slot), genome.mode == "recurrent")
