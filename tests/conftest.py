"""Shared fixtures: a seeded Generator and a tiny, fast experiment config."""

from __future__ import annotations

import numpy as np
import pytest

from rtneat.config import Config
from rtneat.experiments.registry import load_experiment


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture
def tiny_config() -> Config:
    """XOR2 from a full start with a small budget: a whole run takes a fraction of a second."""
    return load_experiment(
        "xor2-connected", ["run.reproductions=120", "run.checkpoint_every=50", "population.size=20"]
    )
