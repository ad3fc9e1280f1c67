"""Versioned JSON genomes and checkpoints: round trips, and bad files refused with one line."""

from __future__ import annotations

import json

import pytest

from helpers import store_holding
from rtneat.config import MutationConfig
from rtneat.errors import CheckpointError, InvalidGenomeError
from rtneat.genome import initial_genome, new_registry
from rtneat.genome.genome import first_hidden_id
from rtneat.genome.store import get_genome
from rtneat.io.jsonio import (
    genome_from_dict,
    genome_to_dict,
    load_checkpoint,
    load_genome,
    row_to_columns,
    save_genome,
)
from rtneat.mutation.neat import add_node, mutation_params


@pytest.fixture
def genome(rng):
    """A fully connected 3-input genome with one split gene (a hidden node), fitness 0.75."""
    registry = new_registry(first_hidden_id(3, 1))
    store = store_holding([initial_genome(3, 1, registry, rng, connected=True)])
    assert add_node(store, 0, registry, rng, mutation_params(MutationConfig(), 0, 1.0, False))
    store.fitness[0] = 0.75
    return get_genome(store, 0)


def test_a_genome_in_columns_is_the_same_genome_as_in_rows(genome):
    columns = row_to_columns(store_holding([genome]), 0, genome.mode)
    assert columns["version"] == 2
    assert list(columns["nodes"]) == ["id", "type", "activation", "response"]
    rows = genome_to_dict(genome)
    for key in ("nodes", "connections"):
        table = columns[key]
        assert [
            dict(zip(table, v, strict=True)) for v in zip(*table.values(), strict=True)
        ] == rows[key]
    loaded = genome_from_dict(columns)
    assert loaded == genome
    assert list(loaded.connections.items()) == list(genome.connections.items())  # in order


def test_columns_of_different_lengths_are_refused_naming_the_field(genome):
    columns = row_to_columns(store_holding([genome]), 0, genome.mode)
    columns["connections"]["weight"].pop()
    unequal = r"connections\.weight: \d+ entries, but connections\.innovation has \d+"
    with pytest.raises(InvalidGenomeError, match=unequal):
        genome_from_dict(columns)
    columns = row_to_columns(store_holding([genome]), 0, genome.mode)
    del columns["nodes"]["response"]
    with pytest.raises(InvalidGenomeError, match="missing field 'response'"):
        genome_from_dict(columns)


def test_a_genome_file_round_trips_exactly(tmp_path, genome):
    path = tmp_path / "g.json"
    save_genome(path, genome)
    data = json.loads(path.read_text())
    assert data["format"] == "rtneat.genome" and data["version"] == 1
    assert set(data["connections"][0]) == {"innovation", "in", "out", "weight", "enabled"}
    assert set(data["nodes"][0]) == {"id", "type", "activation", "response"}
    loaded = load_genome(path)
    assert loaded == genome
    assert list(loaded.connections.items()) == list(genome.connections.items())  # in order
    assert loaded.hidden_ids == genome.hidden_ids == [5]


def _write(tmp_path, data):
    path = tmp_path / "bad.json"
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


def test_a_truncated_genome_file_is_refused(tmp_path, genome):
    text = json.dumps(genome_to_dict(genome))
    with pytest.raises(CheckpointError, match="corrupt or truncated"):
        load_genome(_write(tmp_path, text[: len(text) // 2]))


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda d: d.update(format="other"), "format"),
        (lambda d: d.update(version=7), "version 7"),
        (lambda d: d["connections"][0].pop("weight"), "missing field 'weight'"),
        (lambda d: d["connections"][0].update(out=0), "enters input/bias"),
        (lambda d: d["connections"][0].update(out=999), "missing node 999"),
        (
            lambda d: d["connections"].append(dict(d["connections"][0], innovation=77)),
            "two connection genes",
        ),
        (lambda d: d["nodes"][0].update(type="banana"), "banana"),
    ],
)
def test_a_genome_file_that_breaks_the_schema_or_an_invariant_is_refused(
    tmp_path, genome, change, message
):
    data = genome_to_dict(genome)
    change(data)
    with pytest.raises(CheckpointError, match=message):
        load_genome(_write(tmp_path, data))


def test_a_cycle_in_a_feedforward_genome_file_is_refused(tmp_path, genome):
    data = genome_to_dict(genome)
    hidden = next(n["id"] for n in data["nodes"] if n["type"] == "hidden")
    into = next(c for c in data["connections"] if c["out"] == hidden)
    out_of = next(c for c in data["connections"] if c["in"] == hidden)
    data["connections"].append(
        {"innovation": 500, "in": out_of["out"], "out": hidden, "weight": 1.0, "enabled": False}
    )
    assert into  # the new gene closes output -> hidden, itself refused as leaving an output
    with pytest.raises(CheckpointError):
        load_genome(_write(tmp_path, data))


def test_a_checkpoint_with_the_wrong_format_or_garbage_is_refused(tmp_path):
    with pytest.raises(CheckpointError, match="not an rtneat checkpoint"):
        load_checkpoint(_write(tmp_path, {"format": "rtneat.genome"}))
    with pytest.raises(CheckpointError, match="corrupt or truncated"):
        load_checkpoint(_write(tmp_path, '{"format": "rtneat.checkpoint", "ver'))
