"""The float32 sigmoid: compiled and plain Python agree bit for bit, and it is float32-accurate."""

from __future__ import annotations

import numpy as np
import pytest

from rtneat.jit import jit_enabled
from rtneat.network.activations import sigmoid32

needs_numba = pytest.mark.skipif(not jit_enabled(), reason="RTNEAT_NO_JIT=1: nothing compiled")


def float32_grid() -> np.ndarray:
    """Every float32 in ±[2^-20, 90] at a stride of 1024 ulps, plus zeros, tiny, huge and NaN."""
    low = np.float32(2.0**-20).view(np.int32)
    high = np.float32(90.0).view(np.int32)
    positive = np.arange(low, high, 1024, dtype=np.int32).view(np.float32)
    special = np.array(
        [0.0, -0.0, 1e-45, 1e-30, 86.9, 87.0, 87.1, 88.8, 100.0, 1e30, np.inf, np.nan],
        dtype=np.float32,
    )
    return np.concatenate([positive, -positive, special, -special])


def sigmoid32_of(z: np.ndarray, function=sigmoid32) -> np.ndarray:  # type: ignore[no-untyped-def]
    z = np.asarray(z, dtype=np.float32)
    y = np.empty_like(z)
    scale = np.empty_like(z)
    with np.errstate(invalid="ignore"):  # plain Python: NaN → int32, the compiler's garbage
        function(z, y, scale, scale.view(np.int32))
    return y


@needs_numba
def test_compiled_sigmoid32_equals_the_same_source_run_as_plain_python_bit_for_bit() -> None:
    grid = float32_grid()
    z = np.concatenate([grid[::61], grid[-24:]])  # plain Python takes µs a value
    got = sigmoid32_of(z)
    want = sigmoid32_of(z, sigmoid32.py_func)
    assert got.dtype == want.dtype == np.float32
    assert np.array_equal(got.view(np.int32), want.view(np.int32))


def test_sigmoid32_is_within_float32_rounding_of_the_exact_sigmoid() -> None:
    z = float32_grid()
    z = z[np.isfinite(z)]
    got = sigmoid32_of(z).astype(np.float64)
    with np.errstate(over="ignore"):
        exact = 1.0 / (1.0 + np.exp(-z.astype(np.float64)))
    error = np.abs(got - exact)
    assert error.max() < 1e-7  # the documented bounds (`activations.sigmoid32`)
    unclamped = z >= -87.0
    ulp = np.spacing(exact.astype(np.float32)).astype(np.float64)
    assert (error / ulp)[unclamped].max() <= 2.5
    assert error[~unclamped].max() < 2e-38


def test_sigmoid32_handles_infinities_and_nan() -> None:
    y = sigmoid32_of(np.array([np.inf, -np.inf, np.nan], np.float32))
    assert y[0] == 1.0 and 0.0 < y[1] < 2e-38 and np.isnan(y[2])


def test_sigmoid32_is_monotone_and_symmetric_enough() -> None:
    z = np.sort(float32_grid()[np.isfinite(float32_grid())])
    y = sigmoid32_of(z)
    assert np.all(np.diff(y) >= 0)
    np.testing.assert_allclose(y + sigmoid32_of(-z), 1.0, atol=2.5e-7)
