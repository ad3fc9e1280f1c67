"""The library as a careless caller meets it (issue 20, must-hold 9), as tests/test_fuzz_cli.py
does the command line: whatever `Config.replace`, a damaged saved `Population` or a fitness
gives, the answer is a value or an `RtneatError` (one line), never another exception, and a
run that fails keeps what it saved. A signal would end this process: the suite would fail."""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rtneat
from rtneat.config import config_from_dict, section_types
from rtneat.errors import RtneatError
from rtneat.experiments.runner import Run
from rtneat.io.jsonio import save_checkpoint

FEW = settings(max_examples=30, deadline=None, suppress_health_check=list(HealthCheck))

# What a caller might put anywhere: wrong types, the edges of every range, huge and tiny.
ODD = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([0, 1, -1, 2, 2**62, 2**62 + 1, 0.5, 1.7, -0.0, 1e-320, 1e308]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5),
    st.lists(st.integers(-3, 3), max_size=3),
    st.just({}),
)

SMALL_PYTHON = {"task.type": "python", "task.inputs": 2, "task.outputs": 1,
                "run.stop_fitness": 2.0, "population.size": 8, "run.reproductions": 40,
                "run.checkpoint_every": 10, "population.min_lifetime": 2.0}  # fmt: skip


def _keys() -> list[tuple[str, str]]:
    return [(name, f.name) for name, kind in section_types().items()
            for f in dataclasses.fields(kind)]  # fmt: skip


@FEW
@given(key=st.sampled_from(_keys()), value=ODD)
def test_config_replace_gives_a_checked_config_or_one_config_error(key, value) -> None:
    config = rtneat.load_config("xor3")
    section, name = key
    try:
        changed = config.replace(
            **{section: dataclasses.replace(getattr(config, section), **{name: value})}
        )
    except RtneatError as exc:
        assert "\n" not in str(exc) and str(exc).startswith(f"{section}.{name}: ")
        return
    # Accepted: loading accepts it too (the same checks), unless a cross-key check refuses it.
    try:
        rtneat.config.validate(changed)
    except RtneatError as exc:
        assert "\n" not in str(exc)
        return
    assert config_from_dict(changed.to_dict()) == changed


@pytest.fixture(scope="module")
def saved_population(tmp_path_factory) -> tuple[Path, dict[str, Any], list[tuple[Any, ...]]]:
    population = rtneat.Population(rtneat.load_config("xor3", SMALL_PYTHON), seed=1)
    rng = np.random.default_rng(0)
    for _ in range(12):
        population.fitness[:] = rng.uniform(0, 1, population.size)
        population.tick()
    assert population.reproductions > 0
    state = population.state()
    return tmp_path_factory.mktemp("saved"), state, list(_leaves(state))


def _leaves(data: Any, path: tuple[Any, ...] = ()) -> Any:
    if isinstance(data, dict):
        for key, value in data.items():
            yield from _leaves(value, (*path, key))
    elif isinstance(data, list) and data:
        for index in {0, len(data) - 1}:
            yield from _leaves(data[index], (*path, index))
    else:
        yield path


@FEW
@given(data=st.data())
def test_a_damaged_saved_population_loads_or_is_one_checkpoint_error(saved_population, data):
    directory, state, leaves = saved_population
    damaged = copy.deepcopy(state)
    for _ in range(data.draw(st.integers(1, 3))):
        where = data.draw(st.sampled_from(leaves))
        value = data.draw(ODD.filter(lambda v: not (isinstance(v, float) and not math.isfinite(v))))
        target = damaged
        try:
            for key in where[:-1]:
                target = target[key]
            target[where[-1]] = value
        except (KeyError, IndexError, TypeError):
            continue  # an earlier damage changed the shape there
    path = directory / "population.json"
    save_checkpoint(path, damaged)  # re-sealed: the state check, not the digest, must refuse
    try:
        loaded = rtneat.Population.load(path)
    except RtneatError as exc:
        assert "\n" not in str(exc)
        return
    loaded.fitness[:] = 0.5  # what loads must run
    loaded.tick()


class Strange:
    """A number-like object whose conversion fails."""

    def __float__(self) -> float:
        raise OverflowError("no")


FITNESS = st.one_of(
    ODD,
    st.sampled_from(
        [
            np.float32(0.5),
            np.int64(3),
            np.bool_(True),
            np.array(0.5),
            np.array([0.5]),
            Strange(),
            "0.5",
            b"1",
            1e101,
            1e100,
        ]
    ),  # fmt: skip
)


@FEW
@given(value=FITNESS, at=st.integers(1, 30))
def test_any_fitness_return_value_scores_or_is_one_fitness_error(tmp_path_factory, value, at):
    calls = [0]

    def fitness(network: Any) -> Any:
        calls[0] += 1
        return value if calls[0] >= at else 0.25

    out = tmp_path_factory.mktemp("run") / "run"
    config = rtneat.load_config("xor3", SMALL_PYTHON)
    try:
        result = rtneat.evolve(config, fitness, seed=1, out=out, progress=False)
    except RtneatError as exc:
        assert str(exc).startswith("slot ") and "\n" not in str(exc)
        if at > 8 + 10:  # a checkpoint (every 10, after the 8 initial) came before the failure
            assert "rtneat resume" in str(exc)
            resumed = Run.from_checkpoint(out / "checkpoint.json", lambda network: 0.25)
            assert resumed.reproductions >= 10
        return
    assert isinstance(result.best_fitness, float) and 0 <= result.best_fitness <= 1e100
    assert json.loads((out / "summary.json").read_text())["reproductions"] == result.reproductions
