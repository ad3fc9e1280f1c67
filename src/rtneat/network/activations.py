"""Named node activations, each applied as `f(response · x)` (thesis eq. 3 for the sigmoid)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.floating]


def sigmoid(z: Array) -> Array:
    """Logistic 1/(1+exp(-z)); written with exp of a non-positive number so it never overflows."""
    e = np.exp(-np.abs(z))
    return np.where(z >= 0, 1.0 / (1.0 + e), e / (1.0 + e))


def gauss(z: Array) -> Array:
    return np.exp(-(z * z))


def identity(z: Array) -> Array:
    return z


def relu(z: Array) -> Array:
    return np.maximum(z, 0.0)


ACTIVATION_FUNCTIONS: dict[str, Callable[[Array], Array]] = {
    "sigmoid": sigmoid,
    "tanh": np.tanh,
    "identity": identity,
    "relu": relu,
    "gauss": gauss,
}
