"""Node activations, each applied as `act(response · x)` (thesis eq. 3 for the sigmoid), by code
(`genome.store.ACTIVATION_CODES`), in compiled code or plain Python (RTNEAT_NO_JIT) alike.

- `activate(code, z)`: one value; the sigmoid written with `exp` of a non-positive number, so it
  never overflows (libm `exp`, as every float64 evaluation).
- `sigmoid_block`: the sigmoid over a block of sums, as the population evaluator runs it. float64
  uses libm `exp`, as `activate`; float32 uses `sigmoid32`, a branch-free polynomial exp in plain
  float32 arithmetic that LLVM vectorises (the same bits jitted or not: tests check).
- Recurrent state is bounded (`bounded`): a node's value is kept within ±`RECURRENT_BOUND`.
  Identity and relu nodes on a cycle otherwise grow geometrically (an identity output with a
  self-loop of weight 2 doubles every step) until float32 overflows, and then `inf - inf` gives
  NaN. The bound is far above any value a feed-forward network of bounded inputs reaches (it is
  applied in recurrent mode only), and the game's world maps outputs through tanh, whose value at
  ±2^20 is ±1 exactly in float32 and float64: the limit of tanh at ±inf.
"""

from __future__ import annotations

import math

import numpy as np

from rtneat.jit import jit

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
RECURRENT_BOUND = 2.0**20  # |value| of any node in recurrent mode (see the module docstring)
HALF = np.float32(0.5)
ONE = np.float32(1.0)


@jit
def activate(code: int, z: float) -> float:
    """Scalar activation by code: sigmoid, tanh, identity, relu, gauss (`ACTIVATION_CODES`).

    Computed in float64 whatever `z`'s width: compiled code would call float32 libm functions
    on a float32 `z` (`tanhf`), plain Python float64 ones, and the bits would differ."""
    x = np.float64(z)
    if code == 0:
        e = math.exp(-abs(x))
        return 1.0 / (1.0 + e) if x >= 0 else e / (1.0 + e)
    if code == 1:
        return math.tanh(x)
    if code == 2:
        return x
    if code == 3:
        return x if x > 0.0 else 0.0
    return math.exp(-(x * x))


@jit
def bounded(x: float) -> float:
    """`x` within ±`RECURRENT_BOUND` (NaN stays NaN: no finite state leads to it)."""
    if x > RECURRENT_BOUND:
        return RECURRENT_BOUND
    if x < -RECURRENT_BOUND:
        return -RECURRENT_BOUND
    return x


@jit
def sigmoid32(z: np.ndarray, y: np.ndarray, scale: np.ndarray, scale_bits: np.ndarray) -> None:
    """`y = 1/(1+exp(-z))` over float32 blocks, branch free; `scale_bits` is `scale`'s int32 view.

    Max error against the exact sigmoid: below 1e-7 absolute (8.9e-8 measured) and 2.5 float32
    ulps (2.13 measured) for z ≥ -87; below -87, where exp is clamped, under 2e-38 absolute
    (tests/network/test_activations.py measures it on every 1024th float32 in ±[2^-20, 90]).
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


@jit
def sigmoid_block(
    z: np.ndarray, y: np.ndarray, scale: np.ndarray, scale_bits: np.ndarray, count: int
) -> None:
    """`y[:count] = sigmoid(z[:count])`: `sigmoid32` in float32, libm `exp` as `activate` in float64."""
    if z.itemsize == 4:
        sigmoid32(z[:count], y[:count], scale[:count], scale_bits[:count])
    else:
        for i in range(count):
            e = math.exp(-abs(z[i]))
            y[i] = (1.0 if z[i] >= 0 else e) / (1.0 + e)
