"""Compiled network evaluation (numba kernels; `rtneat.jit` compiles them off-thread).

The kernel follows SPEC §1: inputs and bias (1.0) take their values, every other node, in
topological order, is `act(response · Σ w·value(src))` over its enabled incoming connections,
summed left to right in gene order (no fused multiply-add, libm `exp`/`tanh`).

- `population_step`: one step of every agent over a per-agent packed layout (each agent's node
  records and connections contiguous in evaluation order, node values in a small per-agent block).
"""

from __future__ import annotations

import math

import numpy as np

from rtneat.jit import kernel

# Activation codes shared with network/population.py and tasks/truth_table.py.
ACTIVATION_CODES = {"sigmoid": 0, "tanh": 1, "identity": 2, "relu": 3, "gauss": 4}


def activate(code: int, z: float) -> float:
    """Scalar activation by code; the sigmoid as `activations.sigmoid` writes it (no overflow)."""
    if code == 0:
        e = math.exp(-abs(z))
        return 1.0 / (1.0 + e) if z >= 0 else e / (1.0 + e)
    if code == 1:
        return math.tanh(z)
    if code == 2:
        return z
    if code == 3:
        return z if z > 0.0 else 0.0
    return math.exp(-(z * z))


_STEP = (
    "void({t}[:, :], {t}[:, :], {t}[:], {t}[:], int64[:], int64[:], int64[:], int64[:],"
    " int32[:], int32[:], int32[:], int8[:], float64[:], int32[:], {t}[:], int64, int64)"
)


@kernel([_STEP.format(t="float64"), _STEP.format(t="float32")], helpers=("activate",))
def population_step(
    inputs: np.ndarray,
    outputs: np.ndarray,
    values: np.ndarray,
    previous: np.ndarray,
    value_base: np.ndarray,
    record_start: np.ndarray,
    record_count: np.ndarray,
    connection_start: np.ndarray,
    record_node: np.ndarray,
    record_forward: np.ndarray,
    record_back: np.ndarray,
    record_activation: np.ndarray,
    record_response: np.ndarray,
    source: np.ndarray,
    weight: np.ndarray,
    num_inputs: int,
    num_outputs: int,
) -> None:
    """One step of every agent: agent a's nodes live at `values[value_base[a] + local]`.

    Local layout: inputs 0..k-1, bias k, outputs k+1..k+m, then hidden nodes. Agent a's records
    (one per non-source node, in evaluation order) start at `record_start[a]`, its connections at
    `connection_start[a]`, consumed in order: record r sums `record_forward[r]` connections over
    this step's values, then `record_back[r]` back edges over `previous` (recurrent mode).
    """
    k, m = num_inputs, num_outputs
    for a in range(inputs.shape[0]):
        base = value_base[a]
        cell = values[base:]  # this agent's block: local indices address it directly
        for j in range(k):
            cell[j] = inputs[a, j]
        cell[k] = 1.0
        c = connection_start[a]
        first = record_start[a]
        for r in range(first, first + record_count[a]):
            total = 0.0
            end = c + record_forward[r]
            while c < end:
                total += weight[c] * cell[np.uint32(source[c])]
                c += 1
            if record_back[r]:
                delayed = 0.0
                end = c + record_back[r]
                while c < end:
                    delayed += weight[c] * previous[base + source[c]]
                    c += 1
                total += delayed
            z = record_response[r] * total
            code = record_activation[r]
            if code == 0:  # the sigmoid, inline: by far the most common node
                e = math.exp(-abs(z))
                y = 1.0 / (1.0 + e) if z >= 0 else e / (1.0 + e)
            else:
                y = activate(code, z)
            cell[np.uint32(record_node[r])] = y
        for j in range(m):
            outputs[a, j] = cell[k + 1 + j]
