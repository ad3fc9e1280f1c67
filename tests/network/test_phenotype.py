"""The single-genome evaluator on a network small enough to compute by hand (SPEC §1)."""

from __future__ import annotations

import math

import numpy as np

from rtneat.genome import ConnectionGene, Genome, NodeGene, NodeType
from rtneat.network import compile_genome


def _sigmoid(x: float) -> float:
    return 1.0 / (1.0 + math.exp(-x))


def _hand_genome(mode: str = "feedforward") -> Genome:
    """Inputs 0, 1; bias 2; output 3 (sigmoid); hidden 4 (tanh, response 2)."""
    nodes = {
        0: NodeGene(0, NodeType.INPUT, "identity"),
        1: NodeGene(1, NodeType.INPUT, "identity"),
        2: NodeGene(2, NodeType.BIAS, "identity"),
        3: NodeGene(3, NodeType.OUTPUT, "sigmoid", 1.0),
        4: NodeGene(4, NodeType.HIDDEN, "tanh", 2.0),
    }
    genes = [
        ConnectionGene(0, 0, 4, 0.5),
        ConnectionGene(1, 1, 4, -1.0),
        ConnectionGene(2, 2, 3, 0.25),
        ConnectionGene(3, 4, 3, 2.0),
        ConnectionGene(4, 0, 3, 3.0, enabled=False),
    ]
    return Genome(nodes, {g.innovation: g for g in genes}, mode)  # type: ignore[arg-type]


def test_hand_computed_feedforward_network_evaluates_exactly() -> None:
    x0, x1 = 1.0, 0.5
    hidden = math.tanh(2.0 * (0.5 * x0 - 1.0 * x1))  # tanh(2·0) = 0
    expected = _sigmoid(0.25 * 1.0 + 2.0 * hidden)  # disabled 0→3 contributes nothing
    out = compile_genome(_hand_genome()).evaluate(np.array([[x0, x1]]))
    assert out.shape == (1, 1)
    assert out[0, 0] == expected == _sigmoid(0.25)


def test_batch_rows_are_independent() -> None:
    net = compile_genome(_hand_genome())
    rows = np.array([[1.0, 0.5], [2.0, -1.0]])
    hidden = math.tanh(2.0 * (0.5 * 2.0 - 1.0 * -1.0))  # tanh(4)
    out = net.evaluate(rows)
    assert out[0, 0] == _sigmoid(0.25)
    assert math.isclose(out[1, 0], _sigmoid(0.25 + 2.0 * hidden), rel_tol=0, abs_tol=1e-15)


def test_node_without_incoming_connections_is_act_of_zero() -> None:
    genome = _hand_genome()
    genome.connections = {}
    assert compile_genome(genome).evaluate(np.zeros((1, 2)))[0, 0] == 0.5


def test_recurrent_self_loop_reads_previous_step() -> None:
    genome = _hand_genome("recurrent")
    genome.connections[5] = ConnectionGene(5, 3, 3, -4.0)  # output feeds itself back
    net = compile_genome(genome)
    x = np.array([[1.0, 0.5]])
    first, state = net.activate(x)
    assert first[0, 0] == _sigmoid(0.25)  # the back edge reads 0 on the first step
    second, _ = net.activate(x, state)
    assert second[0, 0] == _sigmoid(0.25 - 4.0 * _sigmoid(0.25))
