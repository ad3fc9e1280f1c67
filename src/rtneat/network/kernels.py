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


def activate(code, z):  # type: ignore[no-untyped-def]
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
    "void({t}[:, :], {t}[:, :], {t}[:], {t}[:], int64[:], int64[:], int64[:], int32[:],"
    " int64[:], int64[:], int64[:], int8[:], float64[:], int32[:], {t}[:], int64, int64)"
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
    record_node: np.ndarray,
    record_forward: np.ndarray,
    record_back: np.ndarray,
    record_end: np.ndarray,
    record_activation: np.ndarray,
    record_response: np.ndarray,
    source: np.ndarray,
    weight: np.ndarray,
    num_inputs: int,
    num_outputs: int,
) -> None:
    """One step of every agent: agent a's nodes live at `values[value_base[a] + local]`.

    Local layout: inputs 0..k-1, bias k, outputs k+1..k+m, then hidden nodes. Record r (one per
    non-source node, in evaluation order) sums connections `[record_forward[r], record_back[r])`
    over this step's values and `[record_back[r], record_end[r])` (recurrent back edges) over
    `previous`, the last step's values.
    """
    k, m = num_inputs, num_outputs
    for a in range(inputs.shape[0]):
        base = value_base[a]
        for j in range(k):
            values[base + j] = inputs[a, j]
        values[base + k] = 1.0
        first = record_start[a]
        for r in range(first, first + record_count[a]):
            total = 0.0
            for c in range(record_forward[r], record_back[r]):
                total += weight[c] * values[base + source[c]]
            end = record_end[r]
            if end > record_back[r]:
                delayed = 0.0
                for c in range(record_back[r], end):
                    delayed += weight[c] * previous[base + source[c]]
                total += delayed
            z = record_response[r] * total
            values[base + record_node[r]] = activate(record_activation[r], z)
        for j in range(m):
            outputs[a, j] = values[base + k + 1 + j]
