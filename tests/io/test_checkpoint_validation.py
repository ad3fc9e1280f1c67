"""A checkpoint is checked as a whole before anything resumes (issue 12, "What must hold" 4).

Each mutation below is re-sealed (a fresh digest), so it is the state check that refuses it;
the digest and the config.toml check refuse what passes the state check.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import pytest

from rtneat.errors import CheckpointError
from rtneat.experiments.runfiles import METRICS_FIELDS
from rtneat.experiments.runner import Run, run_experiment
from rtneat.io.checkpoint import DIGEST, content_digest, seal, validate_checkpoint


@pytest.fixture
def checkpoint(tmp_path, tiny_config):
    run_experiment(tiny_config, 1, tmp_path)
    return tmp_path / "checkpoint.json"


def _edit(path, change: Callable[[dict[str, Any]], None], reseal: bool | str = True) -> None:
    data = json.loads(path.read_text())
    change(data)
    if reseal == "digest only":
        data[DIGEST] = content_digest(data)
    elif reseal:
        data = seal(data)
    path.write_text(json.dumps(data))


def _set(*keys: Any, value: Any) -> Callable[[dict[str, Any]], None]:
    def change(data: dict[str, Any]) -> None:
        target = data
        for key in keys[:-1]:
            target = target[key]
        target[keys[-1]] = value

    return change


MUTATIONS = {
    "fitness negative": (_set("population", "fitness", 3, value=-1.0), "population.fitness[3]"),
    "fitness short": (lambda d: d["population"]["fitness"].pop(), "population.fitness: 19 entries"),
    "genomes long": (
        lambda d: d["population"]["genomes"].append(d["population"]["genomes"][0]),
        "population.genomes: 21 entries",
    ),
    "age negative": (_set("population", "age", 2, value=-5), "population.age[2]"),
    "age float": (_set("population", "age", 2, value=1.5), "population.age[2]"),
    "reproductions negative": (
        _set("population", "reproductions", value=-1),
        "population.reproductions",
    ),
    "ticks huge": (_set("population", "ticks", value=2**70), "population.ticks"),
    "threshold negative": (
        _set("population", "speciation", "threshold", value=-0.5),
        "population.speciation.threshold",
    ),
    "slot in no species": (
        lambda d: d["population"]["speciation"]["species"][0]["members"].pop(0),
        "is in no species",
    ),
    "slot in two species": (
        lambda d: d["population"]["speciation"]["species"].append(
            {**d["population"]["speciation"]["species"][0], "id": 0}
        ),
        "is in species",
    ),
    "registry collides with inputs": (
        _set("problem", "registry", "next_node", value=1),
        "problem.registry.next_node",
    ),
    "metrics row without a field": (
        lambda d: d["metrics"][0].pop("threshold"),
        "metrics[0]: missing field 'threshold'",
    ),
    "config invalid": (_set("config", "population", "size", value=1), "the config inside"),
    "innovation beyond the registry": (
        lambda d: _huge_innovation(d["population"]["genomes"][4]),
        "population.genomes[4] connection innovation: 1099511627776 is not in [0, ",
    ),
    "best genome's innovation beyond the registry": (
        lambda d: _huge_innovation(d["best_genome"]),
        "best_genome connection innovation: 1099511627776",
    ),
    "representative's innovation beyond the registry": (
        lambda d: _huge_innovation(d["population"]["speciation"]["species"][0]["representative"]),
        "species[0].representative connection innovation: 1099511627776",
    ),
}


def _huge_innovation(genome: dict[str, Any]) -> None:
    connections = genome["connections"]
    if isinstance(connections, dict):  # columns (version 2)
        connections["innovation"][0] = 2**40
    else:
        connections[0]["innovation"] = 2**40


@pytest.mark.parametrize("name", MUTATIONS)
def test_an_inconsistent_checkpoint_is_refused_in_one_line_naming_the_field(checkpoint, name):
    change, fragment = MUTATIONS[name]
    _edit(checkpoint, change)
    with pytest.raises(CheckpointError) as caught:
        Run.from_checkpoint(checkpoint)
    message = str(caught.value)
    assert fragment in message and "\n" not in message
    assert message.startswith(str(checkpoint))


def test_an_edited_value_fails_the_digest(checkpoint):
    _edit(checkpoint, _set("best_fitness", value=2.0), reseal=False)
    with pytest.raises(CheckpointError, match="does not match its digest"):
        Run.from_checkpoint(checkpoint)


def test_a_nan_fitness_is_refused(checkpoint):
    _edit(checkpoint, _set("population", "fitness", 0, value=float("nan")), reseal=False)
    with pytest.raises(CheckpointError, match="NaN or infinity"):
        Run.from_checkpoint(checkpoint)


def test_another_experiments_name_is_refused(checkpoint):
    _edit(checkpoint, _set("experiment", value="xor3"), reseal="digest only")
    with pytest.raises(CheckpointError, match="experiment: 'xor3' is not the config's"):
        Run.from_checkpoint(checkpoint)


def test_a_checkpoint_without_a_digest_is_refused_as_older(checkpoint):
    _edit(checkpoint, lambda d: d.pop(DIGEST), reseal=False)
    with pytest.raises(CheckpointError, match="written by an older rtneat"):
        Run.from_checkpoint(checkpoint)


def test_a_checkpoint_of_another_config_than_its_directory_is_refused(checkpoint):
    toml = checkpoint.parent / "config.toml"
    toml.write_text(toml.read_text().replace("reproductions = 120", "reproductions = 130"))
    with pytest.raises(CheckpointError, match="does not match .*config.toml"):
        Run.from_checkpoint(checkpoint)
    toml.unlink()  # a checkpoint saved on its own (the API) has nothing to be compared with
    assert Run.from_checkpoint(checkpoint).reproductions == 120


def test_a_sound_checkpoint_passes_and_its_digest_is_of_its_content(checkpoint):
    data = json.loads(checkpoint.read_text())
    validate_checkpoint(data, METRICS_FIELDS)
    assert data[DIGEST] == content_digest(data)
    assert data["experiment"] == "xor2-connected"
    assert Run.from_checkpoint(checkpoint).reproductions == 120


def test_a_checkpoint_file_is_its_sealed_state_encoded_once(checkpoint):
    from rtneat.io.checkpoint import sealed_text
    from rtneat.io.checkpoint import verify_digest as verify

    written = checkpoint.read_text()
    state = {k: v for k, v in json.loads(written).items() if k not in (DIGEST, "experiment")}
    text = sealed_text(state)
    assert text == written
    assert json.loads(text) == seal(state)
    verify(json.loads(text))
    assert text.endswith(f'"{DIGEST}":"{content_digest(seal(state))}"}}\n')


def test_a_python_task_checkpoint_with_an_emptied_registry_is_refused(tmp_path):
    import rtneat

    config = rtneat.load_config("xor2-connected", {
        "task.type": "python", "task.inputs": 2, "task.outputs": 1, "run.reproductions": 60,
        "run.checkpoint_every": 50, "population.size": 20,
        "task.fitness": "fitness_examples:xor3"})  # fmt: skip
    rtneat.evolve(config, lambda network: 0.5, out=tmp_path, progress=False)
    empty = {"connections": [], "splits": [], "next_innovation": 0, "next_node": 4}
    _edit(tmp_path / "checkpoint.json", _set("problem", "registry", value=empty))
    with pytest.raises(CheckpointError, match="connection innovation: 0 is not in"):
        Run.from_checkpoint(tmp_path / "checkpoint.json")
