"""Shared fixtures: a seeded Generator and a tiny, fast experiment config."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from rtneat.config import Config
from rtneat.experiments.registry import load_experiment
from rtneat.io.jsonio import genome_from_dict, genome_to_dict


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
    """A run's checkpoint as canonical JSON, without its wall time, every genome in rows (the
    core writes columns, the reference rows): equal text, equal runs."""
    data = dict(run.checkpoint_state())
    del data["wall_s"]
    population = data["population"]
    population["genomes"] = [as_rows(g) for g in population["genomes"]]
    for species in population["speciation"]["species"]:
        species["representative"] = as_rows(species["representative"])
    return json.dumps(data, sort_keys=True)


def as_rows(genome: Any) -> Any:
    """A genome's JSON form in rows (version 1), whichever it was written in; a vector agent's
    point as it is."""
    if isinstance(genome, dict) and genome.get("format") == "rtneat.genome":
        return genome_to_dict(genome_from_dict(genome))
    return genome


@pytest.fixture
def run_state() -> Callable[[Any], str]:
    """`checkpoint_text`: a shipped or a reference run's state, to compare bit for bit."""
    return checkpoint_text


# -- the compiled core, loaded once -------------------------------------------------------------


@pytest.fixture(scope="session", autouse=True)
def compiled_core() -> None:
    """Compile (or load from numba's cache) every kind of run the suite starts, once, before any
    test: tests that run the CLI in a subprocess then load the cache in a second instead of
    compiling for minutes on a fresh machine, and stay within their time limits."""
    from rtneat.experiments.registry import load_experiment
    from rtneat.experiments.runner import warm_up_core
    from rtneat.tasks.game import EvolvingGame

    for name, overrides in [
        ("xor2-connected", []),
        ("xor3", ["network.mode=recurrent"]),
        ("xor3-combined-2", []),
        ("xor3-explore-10", []),
        ("xor3-exploit-0-10", []),
        ("xor3-eda-10-30", []),
        ("vector-agents", []),
        ("xor3", ["run.algorithm=neat"]),
        ("xor3-combined-2", ["run.algorithm=neat"]),
    ]:
        warm_up_core(load_experiment(name, overrides))
    for name in ("game-circle-100", "game-combined-2", "game-eda-2"):
        game = EvolvingGame(load_experiment(name), seed=0, num_agents=8)
        for _ in range(200):  # replacements (and schedules) start after 3 s of 60 ticks
            game.step()
        assert game.reproductions > 0
