"""Compiled network evaluation (numba kernels; `rtneat.jit` compiles them off-thread).

The kernel follows SPEC §1: inputs and bias (1.0) take their values, every other node, in
topological order, is `act(response · Σ w·value(src))` over its enabled incoming connections,
summed left to right in gene order (no fused multiply-add).

- `population_step`: one step of every agent over a per-agent packed layout (each agent's node
  records and connections contiguous, sorted by depth level, node values in a small per-agent
  block), evaluated level by level across the whole population: the nodes of one level never feed
  each other, so their sums are independent work the CPU overlaps (an agent-by-agent walk waits
  on each node before the next), and their sigmoids run as one block.
- Sigmoid: float64 uses libm `exp` (the numpy evaluators' numbers). float32 uses `sigmoid32`, a
  branch-free polynomial exp in plain float32 arithmetic that LLVM vectorises; `sigmoid32_numpy`
  is the same operations in numpy, equal bit for bit (tests check).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from rtneat.jit import kernel

# Activation codes shared with network/population.py and tasks/truth_table.py.
ACTIVATION_CODES = {"sigmoid": 0, "tanh": 1, "identity": 2, "relu": 3, "gauss": 4}

# float32 exp(t) for t in [-87, 0]: t = k·ln2 + r with k = floor(t·log2(e) + 1/2), |r| ≤ ln2/2
# (Cody-Waite: ln2 = LN2_HI + LN2_LO, LN2_HI exact in few bits so k·LN2_HI is exact), then
# exp(r) by Cephes' `expf` polynomial and 2^k written straight into the exponent bits. Clamping at
# -87 keeps 2^k normal (k ≥ -126); exp(-87) ≈ 1.6e-38, so the clamp costs < 2e-38 absolute.
EXP_CLAMP = np.float32(-87.0)
LOG2E = np.float32(1.4426950408889634)
LN2_HI = np.float32(0.693359375)
LN2_LO = np.float32(-2.12194440e-4)
EXP_POLY = tuple(
    np.float32(c)
    for c in (1.9875691500e-4, 1.3981999507e-3, 8.3334519073e-3, 4.1665795894e-2, 1.6666665459e-1)
)
HALF = np.float32(0.5)
ONE = np.float32(1.0)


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


def sigmoid32(z: np.ndarray, y: np.ndarray, scale: np.ndarray, scale_bits: np.ndarray) -> None:
    """`y = 1/(1+exp(-z))` over float32 blocks, branch free; `scale_bits` is `scale`'s int32 view.

    Max error against the exact sigmoid: below 1e-7 absolute (8.9e-8 measured) and 2.5 float32
    ulps (2.13 measured) for z ≥ -87; below -87, where exp is clamped, under 2e-38 absolute
    (tests/network/test_kernels.py measures it on every 1024th float32 in ±[2^-20, 90]).
    """
    c0, c1, c2, c3, c4 = EXP_POLY
    for i in range(z.shape[0]):
        t = -abs(z[i])
        t = EXP_CLAMP if t < EXP_CLAMP else t  # NaN stays NaN
        k = np.floor(t * LOG2E + HALF)
        r = (t - k * LN2_HI) - k * LN2_LO
        p = ((((c0 * r + c1) * r + c2) * r + c3) * r + c4) * r + HALF
        y[i] = p * (r * r) + r + ONE
        scale_bits[i] = (np.int32(k) + np.int32(127)) << np.int32(23)
    for i in range(z.shape[0]):
        e = y[i] * scale[i]  # exp(-|z|)
        y[i] = (ONE if z[i] >= 0 else e) / (ONE + e)


def sigmoid32_numpy(z: NDArray[np.float32]) -> NDArray[np.float32]:
    """`sigmoid32` in numpy: the same float32 operations in the same order, so the same bits."""
    z = np.asarray(z, dtype=np.float32)
    c0, c1, c2, c3, c4 = EXP_POLY
    t = -np.abs(z)
    t = np.where(t < EXP_CLAMP, EXP_CLAMP, t)
    k = np.floor(t * LOG2E + HALF)
    r = (t - k * LN2_HI) - k * LN2_LO
    p = ((((c0 * r + c1) * r + c2) * r + c3) * r + c4) * r + HALF
    y = p * (r * r) + r + ONE
    with np.errstate(invalid="ignore"):  # NaN → int: the same garbage exponent as the kernel's
        bits = (k.astype(np.int32) + np.int32(127)) << np.int32(23)
    e = y * bits.view(np.float32)
    return np.where(z >= 0, ONE, e) / (ONE + e)


# C-contiguous layouts (`[::1]`): with `[:]` numba indexes through strides and LLVM cannot
# vectorise the sigmoid block.
_STEP = (
    "void({t}[:, ::1], {t}[:, ::1], {t}[::1], {t}[::1], int64[::1], int64[::1], int64[::1],"
    " int64[::1], int32[::1], int32[::1], int32[::1], int8[::1], int32[::1], {t}[::1], int32[::1],"
    " {t}[::1], int64[::1], int64[::1], {t}[::1], {t}[::1], int64[::1], int8[::1], float32[::1],"
    " int32[::1], int64, int64)"
)


@kernel([_STEP.format(t="float64"), _STEP.format(t="float32")], helpers=("activate", "sigmoid32"))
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
    record_level: np.ndarray,
    record_response: np.ndarray,
    source: np.ndarray,
    weight: np.ndarray,
    record_cursor: np.ndarray,
    connection_cursor: np.ndarray,
    z: np.ndarray,
    y: np.ndarray,
    target: np.ndarray,
    code: np.ndarray,
    scale: np.ndarray,
    scale_bits: np.ndarray,
    num_inputs: int,
    num_outputs: int,
) -> None:
    """One step of every agent: agent a's nodes live at `values[value_base[a] + local]`.

    Local layout: inputs 0..k-1, bias k, outputs k+1..k+m, then hidden nodes. Agent a's records
    (one per non-source node, sorted by `record_level`, 1, 2, ... with no gaps) start at
    `record_start[a]`, its connections at `connection_start[a]`, consumed in order: record r sums
    `record_forward[r]` connections over this step's values, then `record_back[r]` back edges
    over `previous` (recurrent mode). Level L: every agent's level-L sums go to `z` (with the cell
    each result goes to), then one activation block, then the writes; the cursors remember where
    each agent stopped. `z`, `y`, `target`, `code`, `scale`, `scale_bits` hold a whole level.
    Indices are unsigned so no access pays for negative-index wraparound.
    """
    u1 = np.uint64(1)
    k, m = num_inputs, num_outputs
    for a in range(inputs.shape[0]):
        base = np.uint64(value_base[a])
        for j in range(k):
            values[base + np.uint64(j)] = inputs[a, j]
        values[base + np.uint64(k)] = 1.0
        record_cursor[a] = record_start[a]
        connection_cursor[a] = connection_start[a]
    level = 1
    while True:
        n = np.uint64(0)
        for a in range(inputs.shape[0]):
            r = np.uint64(record_cursor[a])
            end = np.uint64(record_start[a] + record_count[a])
            c = np.uint64(connection_cursor[a])
            base = np.uint64(value_base[a])
            while r < end and record_level[r] == level:
                total = values.dtype.type(0.0)
                stop = c + np.uint64(record_forward[r])
                while c < stop:
                    total += weight[c] * values[base + np.uint64(source[c])]
                    c += u1
                if record_back[r]:
                    delayed = values.dtype.type(0.0)
                    stop = c + np.uint64(record_back[r])
                    while c < stop:
                        delayed += weight[c] * previous[base + np.uint64(source[c])]
                        c += u1
                    total += delayed
                z[n] = record_response[r] * total
                target[n] = base + np.uint64(record_node[r])
                code[n] = record_activation[r]
                n += u1
                r += u1
            record_cursor[a] = r
            connection_cursor[a] = c
        if n == 0:  # an agent's levels have no gaps: an empty level ends every agent
            break
        count = np.int64(n)
        if values.itemsize == 4:
            sigmoid32(z[:count], y[:count], scale[:count], scale_bits[:count])
        else:
            for i in range(count):  # libm exp, as `activate` (no overflow)
                e = math.exp(-abs(z[i]))
                y[i] = (1.0 if z[i] >= 0 else e) / (1.0 + e)
        for i in range(count):
            if code[i] == 0:
                values[np.uint64(target[i])] = y[i]
            else:
                values[np.uint64(target[i])] = activate(code[i], z[i])
        level += 1
    for a in range(inputs.shape[0]):
        base = np.uint64(value_base[a]) + np.uint64(k + 1)
        for j in range(m):
            outputs[a, j] = values[base + np.uint64(j)]
