"""Shared fixtures: a seeded Generator and a tiny, fast experiment config."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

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


# -- the shipped core against the reference (tests/reference, the dict-based oracle) -------------


def checkpoint_text(run: Any) -> str:
    """A run's checkpoint as canonical JSON, without its wall time: equal text, equal runs."""
    data = dict(run.checkpoint_state())
    del data["wall_s"]
    return json.dumps(data, sort_keys=True)


@pytest.fixture
def run_state() -> Callable[[Any], str]:
    """`checkpoint_text`: a shipped or a reference run's state, to compare bit for bit."""
    return checkpoint_text
