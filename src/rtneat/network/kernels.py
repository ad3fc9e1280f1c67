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


# Columns of a node record (`PackedPopulation`): one 8-byte row per node, so a level's walk over
# an agent touches one cache line, not one per column.
NODE, FORWARD, BACK, LEVEL = range(4)

# Agents per block of the walk: all levels of one block run before the next block, so the
# block's records, connections and values stay in L2 cache across its levels.
CHUNK = 512

# C-contiguous layouts (`[::1]`): with `[:]` numba indexes through strides and LLVM cannot
# vectorise the sigmoid block.
_STEP = (
    "void({t}[:, ::1], {t}[:, ::1], {t}[::1], {t}[::1], int64[::1], int64[::1], int64[::1],"
    " int64[::1], uint16[:, ::1], int8[::1], {t}[::1], uint16[::1], {t}[::1], boolean, boolean,"
    " int64[:, ::1], {t}[:, ::1], int64[:, ::1], float32[::1])"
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
    record: np.ndarray,
    record_activation: np.ndarray,
    record_response: np.ndarray,
    source: np.ndarray,
    weight: np.ndarray,
    recurrent: bool,
    scaled: bool,
    cursor: np.ndarray,
    sums: np.ndarray,
    target: np.ndarray,
    scale: np.ndarray,
) -> None:
    """One step of every agent: agent a's nodes live at `values[value_base[a] + local]`.

    Local layout: inputs 0..k-1, bias k, outputs k+1..k+m, then hidden nodes. Agent a's records
    (one per non-source node, sorted by level 1, 2, ... with no gaps) start at `record_start[a]`,
    its connections at `connection_start[a]`, consumed in order: record r sums
    `record[r, FORWARD]` connections over this step's values, then `record[r, BACK]` back edges
    over `previous` (recurrent mode), and writes local cell `record[r, NODE]`.

    Agents go in blocks of `CHUNK`. In a block, back-edge sums come first (recurrent mode), into
    `sums[2]`. Then level L: every agent's level-L sums go to `sums[0]` with the cell each result
    goes to (`target[0]`), one sigmoid block fills `sums[1]`, and the writes follow; the few other
    activations (`target[1]` lists them, `target[2]` their records) are then rewritten by
    `activate`. The walk over a level calls nothing, so the compiler keeps it tight; `recurrent`
    and `scaled` (any response ≠ 1; `1·x` is `x`, so skipping it changes no bit) are
    loop-invariant, so it compiles a copy of the walk for each case. `cursor` rows hold the
    agents still walking (where each stopped): an agent leaves the walk after its last level.
    Indices are unsigned: no access pays for negative-index wraparound.
    """
    u1 = np.uint64(1)
    k, m = inputs.shape[1], outputs.shape[1]
    z, y, delayed = sums[0], sums[1], sums[2]
    scale_bits = scale.view(np.int32)
    for first in range(0, inputs.shape[0], CHUNK):
        last = min(first + CHUNK, inputs.shape[0])
        live = 0  # agents with levels left: (record, connection, end, base) rows of `cursor`
        for a in range(first, last):
            base = np.uint64(value_base[a])
            for j in range(k):
                values[base + np.uint64(j)] = inputs[a, j]
            values[base + np.uint64(k)] = 1.0
            if record_count[a]:
                cursor[live, 0] = record_start[a]
                cursor[live, 1] = connection_start[a]
                cursor[live, 2] = record_start[a] + record_count[a]
                cursor[live, 3] = value_base[a]
                live += 1
            if recurrent:
                edge = np.uint64(connection_start[a])
                for q in range(record_start[a], record_start[a] + record_count[a]):
                    edge += np.uint64(record[q, FORWARD])
                    back_sum = values.dtype.type(0.0)
                    stop = edge + np.uint64(record[q, BACK])
                    while edge < stop:
                        back_sum += weight[edge] * previous[base + np.uint64(source[edge])]
                        edge += u1
                    delayed[q] = back_sum
        level = 1
        while live:
            n = np.uint64(0)
            others = np.uint64(0)
            kept = 0
            for i in range(live):
                r = np.uint64(cursor[i, 0])
                c = np.uint64(cursor[i, 1])
                end = np.uint64(cursor[i, 2])
                base = np.uint64(cursor[i, 3])
                while r < end and record[r, LEVEL] == level:
                    total = values.dtype.type(0.0)
                    stop = c + np.uint64(record[r, FORWARD])
                    while c < stop:
                        total += weight[c] * values[base + np.uint64(source[c])]
                        c += u1
                    if recurrent:  # loop-invariant: compiled as a copy of the loop without it
                        c += np.uint64(record[r, BACK])
                        total += delayed[r]
                    z[n] = record_response[r] * total if scaled else total  # 1·x is x
                    target[0, n] = base + np.uint64(record[r, NODE])
                    if record_activation[r] != 0:  # not a sigmoid: rewritten after the block
                        target[1, others] = n
                        target[2, others] = r
                        others += u1
                    n += u1
                    r += u1
                cursor[kept, 0] = r  # an agent past its last level leaves the walk
                cursor[kept, 1] = c
                cursor[kept, 2] = end
                cursor[kept, 3] = base
                kept += 1 if r < end else 0
            live = kept
            count = np.int64(n)
            if values.itemsize == 4:
                sigmoid32(z[:count], y[:count], scale[:count], scale_bits[:count])
            else:
                for i in range(count):  # libm exp, as `activate` (no overflow)
                    e = math.exp(-abs(z[i]))
                    y[i] = (1.0 if z[i] >= 0 else e) / (1.0 + e)
            for i in range(count):
                values[np.uint64(target[0, i])] = y[i]
            for i in range(np.int64(others)):
                at = np.uint64(target[1, i])
                code = record_activation[np.uint64(target[2, i])]
                values[np.uint64(target[0, at])] = activate(code, z[at])
            level += 1
        for a in range(first, last):
            base = np.uint64(value_base[a]) + np.uint64(k + 1)
            for j in range(m):
                outputs[a, j] = values[base + np.uint64(j)]
