"""A checkpoint checked as a whole before anything resumes from it; its content digest.

`seal` adds the experiment's name and a digest (sha256 of the canonical JSON of everything but
the digest) to a checkpoint; `verify_digest` refuses one whose content no longer matches it, and
one written by an older rtneat without a digest (decision: such a run is rerun, not trusted).
`validate_checkpoint` checks the state the runner's `Run.checkpoint_state` writes: list lengths
against the population size, every slot in exactly one species, finite non-negative fitness,
counters as non-negative integers in range, a finite positive threshold, registry ids above the
genome's fixed nodes and metrics rows with every field. Each problem is one line naming the field.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from fractions import Fraction
from pathlib import Path
from typing import Any

from rtneat.config import (
    MAX_COUNT,
    MAX_FITNESS,
    Config,
    config_from_dict,
    read_toml,
    task_shape,
    with_added_keys,
)
from rtneat.errors import CheckpointError, ConfigError
from rtneat.genome.genome import first_hidden_id

DIGEST = "digest"
OLDER = "written by an older rtneat (it has no content digest); rerun the experiment"


def canonical_json(data: dict[str, Any]) -> str:
    """The canonical JSON of `data` without its digest: sorted keys, no spaces."""
    content = {k: v for k, v in data.items() if k != DIGEST}
    return json.dumps(content, sort_keys=True, separators=(",", ":"), allow_nan=False)


def content_digest(data: dict[str, Any]) -> str:
    """sha256 of the canonical JSON (sorted keys, no spaces) of `data` without its digest."""
    return hashlib.sha256(canonical_json(data).encode()).hexdigest()


def _named(data: dict[str, Any]) -> dict[str, Any]:
    config = data.get("config")
    name = config.get("experiment", {}).get("name") if isinstance(config, dict) else None
    named = {**data, "experiment": name}
    named.pop(DIGEST, None)
    return named


def seal(data: dict[str, Any]) -> dict[str, Any]:
    """The checkpoint with its experiment's name and content digest added."""
    sealed = _named(data)
    return {**sealed, DIGEST: content_digest(sealed)}


def sealed_text(data: dict[str, Any]) -> str:
    """`seal(data)` as the JSON text of a checkpoint file, encoded once: the canonical text
    with its digest appended as the last key (json's C encoder; a checkpoint is written every
    `checkpoint_every` reproductions, so its cost is part of every run's)."""
    text = canonical_json(_named(data))
    digest = hashlib.sha256(text.encode()).hexdigest()
    return f'{text[:-1]},"{DIGEST}":"{digest}"}}\n'  # `text` holds "experiment": never {}


def verify_digest(data: dict[str, Any]) -> None:
    if DIGEST not in data:
        raise CheckpointError(OLDER)
    try:
        expected = content_digest(data)
    except (TypeError, ValueError, RecursionError):
        raise CheckpointError("holds a value JSON does not allow (NaN or infinity)") from None
    if data[DIGEST] != expected:
        raise CheckpointError(
            "content does not match its digest (edited or damaged); it cannot be resumed"
        )


def _fail(where: str, value: Any, allowed: str) -> CheckpointError:
    text = repr(value)
    return CheckpointError(f"{where}: {text[:60]}{'...' if len(text) > 60 else ''} {allowed}")


def _field(data: Any, key: str, kind: type | tuple[type, ...], where: str) -> Any:
    if not isinstance(data, dict) or key not in data:
        raise CheckpointError(f"{where}: missing field {key!r}")
    value = data[key]
    if not isinstance(value, kind) or (isinstance(value, bool) and kind is not bool):
        raise _fail(f"{where}.{key}" if where else key, value, "has the wrong type")
    return value


def _count(value: Any, where: str, low: int = 0, high: int = MAX_COUNT) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise _fail(where, value, f"is not an integer in [{low}, {high}]")
    return value


def _fitness(value: Any, where: str) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not math.isfinite(value) or not 0 <= value <= MAX_FITNESS:
        raise _fail(where, value, f"is not a finite number in [0, {MAX_FITNESS:g}]")
    return float(value)


def _config_inside(data: Any, what: str) -> Config:
    if not isinstance(data, dict):
        raise CheckpointError(f"{what} must be a JSON object")
    raw_config = _field(data, "config", dict, "")
    try:
        return config_from_dict(with_added_keys(raw_config))
    except ConfigError as exc:
        raise CheckpointError(f"the config inside is not valid ({exc})") from None


def validate_checkpoint(data: Any, metrics_fields: Sequence[str] = ()) -> None:
    """Refuse an inconsistent checkpoint with one line naming the field (CheckpointError)."""
    config = _config_inside(data, "a checkpoint")
    if data.get("experiment") != config.experiment.name:
        raise _fail("experiment", data.get("experiment"), "is not the config's experiment.name")
    size = config.population.size
    _count(_field(data, "seed", int, ""), "seed")
    _fitness(_field(data, "best_fitness", (int, float), ""), "best_fitness")
    _fitness(_field(data, "wall_s", (int, float), ""), "wall_s")
    _field(data, "best_genome", dict, "")
    _field(data, "schedule_rng", dict, "")
    _field(data, "schedule", dict, "")
    population = _field(data, "population", dict, "")
    realtime = data.get("realtime")  # a real-time run's (gym_realtime): eq. 11's m in ticks
    lifetime = realtime.get("min_lifetime") if isinstance(realtime, dict) else None
    per_tick = replacements_per_tick(config, _count(lifetime, "realtime.min_lifetime")
                                     if lifetime is not None else 0)  # fmt: skip
    reproductions = validate_population(population, size, per_tick)
    genomes = _genomes(population) + [("best_genome", data["best_genome"])]
    _validate_problem(_field(data, "problem", dict, ""), config.task, genomes)
    _validate_metrics(_field(data, "metrics", list, ""), metrics_fields, reproductions)


def replacements_per_tick(config: Config, min_lifetime: int) -> Fraction:
    """The most replacements a tick makes: |P|·I/m when eq. 11 makes several a tick (m in
    ticks), else one (`tasks.realtime.replacement_rate`, which this layer cannot import)."""
    if min_lifetime <= 0:
        return Fraction(1)
    pop = config.population
    return max(Fraction(1), Fraction(pop.size) * Fraction(pop.ineligible_fraction) / min_lifetime)


def validate_population(population: Any, size: int, per_tick: Fraction = Fraction(1)) -> int:
    """The population part of a checkpoint (`evolution.state.core_to_dict`): one genome, raw
    fitness ≥ 0 and age per agent, counters, every slot in exactly one species; its
    reproductions (at most `per_tick` a tick)."""
    _field(population, "rng", dict, "population")
    for key in ("genomes", "fitness", "age"):
        items = _field(population, key, list, "population")
        if len(items) != size:
            raise CheckpointError(
                f"population.{key}: {len(items)} entries, but population.size is {size}"
            )
    for slot, value in enumerate(population["fitness"]):
        _fitness(value, f"population.fitness[{slot}]")
    for slot, value in enumerate(population["age"]):
        _count(value, f"population.age[{slot}]")
    ticks = _count(_field(population, "ticks", int, "population"), "population.ticks")
    reproductions = _count(
        _field(population, "reproductions", int, "population"), "population.reproductions"
    )
    most = math.floor(ticks * per_tick)
    if reproductions > most:
        allowed = f"is more than the {ticks} ticks" if per_tick == 1 else (
            f"is more than the {most} replacements eq. 11 makes in the {ticks} ticks"
        )  # fmt: skip
        raise _fail("population.reproductions", reproductions, allowed)
    _validate_species(_field(population, "speciation", dict, "population"), size)
    return reproductions


def validate_saved_population(data: Any, *, network_state: bool = True) -> None:
    """Refuse an inconsistent saved `rtneat.Population` (`Population.state`) with one line
    naming the field (CheckpointError); the network state's shapes are checked on loading
    (`network_state=False`: not read, the brains start afresh)."""
    config = _config_inside(data, "a saved Population")
    size = config.population.size
    _count(_field(data, "seed", int, ""), "seed")
    inputs = _count(_field(data, "inputs", int, ""), "inputs", 1)
    outputs = _count(_field(data, "outputs", int, ""), "outputs", 1)
    dtype = _field(data, "dtype", str, "")
    if dtype not in ("float64", "float32"):
        raise _fail("dtype", dtype, "is not float64 or float32")
    _count(_field(data, "min_lifetime", int, ""), "min_lifetime")
    _count(_field(data, "schedule_mutations", int, ""), "schedule_mutations")
    _field(data, "schedule_rng", dict, "")
    _field(data, "schedule", dict, "")
    fitness = _field(data, "fitness", list, "")
    if len(fitness) != size:
        raise CheckpointError(f"fitness: {len(fitness)} values, but population.size is {size}")
    for slot, value in enumerate(fitness):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _fail(f"fitness[{slot}]", value, "is not a number")
    population = _field(data, "population", dict, "")
    lifetime = _count(data["min_lifetime"], "min_lifetime")
    validate_population(population, size, replacements_per_tick(config, lifetime))
    _validate_registry(
        _field(data, "registry", dict, ""), first_hidden_id(inputs, outputs), _genomes(population)
    )
    if not network_state:
        return
    state = _field(data, "network_state", (list, type(None)), "")
    recurrent = config.network.mode == "recurrent"
    if recurrent and not isinstance(state, list):
        raise _fail("network_state", state, "is not a list of each recurrent brain's state")
    if recurrent and len(state) != size:
        raise CheckpointError(f"network_state: {len(state)} brains, but population.size is {size}")
    if not recurrent and state is not None:
        raise _fail("network_state", state, "is not null (the networks are feed-forward)")


def _validate_species(speciation: dict[str, Any], size: int) -> None:
    where = "population.speciation"
    threshold = _field(speciation, "threshold", (int, float), where)
    if not (math.isfinite(threshold) and threshold > 0):
        raise _fail(f"{where}.threshold", threshold, "is not a finite number > 0")
    next_id = _count(_field(speciation, "next_id", int, where), f"{where}.next_id")
    owner: dict[int, int] = {}
    for i, species in enumerate(_field(speciation, "species", list, where)):
        at = f"{where}.species[{i}]"
        sid = _count(_field(species, "id", int, at), f"{at}.id", 0, max(next_id - 1, 0))
        _field(species, "representative", dict, at)
        members = _field(species, "members", list, at)
        if not members:
            raise CheckpointError(f"{at}: species {sid} has no members")
        for slot in members:
            _count(slot, f"{at}.members", 0, size - 1)
            if slot in owner:
                raise CheckpointError(
                    f"{at}.members: slot {slot} is in species {owner[slot]} and {sid}"
                )
            owner[slot] = sid
    missing = sorted(set(range(size)) - set(owner))
    if missing:
        raise CheckpointError(f"{where}.species: slot {missing[0]} is in no species")


def _genomes(population: dict[str, Any]) -> list[tuple[str, Any]]:
    """Every genome a (validated) population part holds, named: its agents' and its species'
    representatives (each goes into the store)."""
    named = [(f"population.genomes[{slot}]", g) for slot, g in enumerate(population["genomes"])]
    for i, species in enumerate(population["speciation"]["species"]):
        named.append((f"population.speciation.species[{i}].representative",
                      species["representative"]))  # fmt: skip
    return named


def _validate_problem(problem: dict[str, Any], task: Any, genomes: list[tuple[str, Any]]) -> None:
    """The registry of a run of networks (every task but the vector agents') against its
    genomes; the input and output ids below it where the config gives the shape (a
    Gymnasium env's spaces give it, and no env is made here)."""
    if task.type not in ("truth_table", "python", "gymnasium"):
        return
    fixed = 0 if task.type == "gymnasium" else first_hidden_id(*task_shape(task))
    _validate_registry(_field(problem, "registry", dict, "problem"), fixed, genomes, "problem.")


def _validate_registry(registry: dict[str, Any], fixed: int, genomes: list[tuple[str, Any]],
                       prefix: str = "") -> None:  # fmt: skip
    """Innovation ids in range, and every genome's nodes below the registry's next node id."""
    where = f"{prefix}registry"
    next_node = _count(_field(registry, "next_node", int, where), f"{where}.next_node", fixed)
    next_innovation = _count(
        _field(registry, "next_innovation", int, where), f"{where}.next_innovation"
    )
    for key, top in (("connections", next_innovation), ("splits", next_node)):
        for i, entry in enumerate(_field(registry, key, list, where)):
            at = f"{where}.{key}[{i}]"
            if not isinstance(entry, list) or len(entry) != 3:
                raise _fail(at, entry, "is not [in, out, id]")
            for value in entry[:2]:
                _count(value, at, 0, next_node - 1)
            _count(entry[2], at, fixed if key == "splits" else 0, top - 1)
    for name, genome in genomes:
        for node_id in _node_ids(genome):
            if isinstance(node_id, int) and node_id >= next_node:
                raise _fail(f"{name} node", node_id, f"is not below {where}.next_node")
        for innovation in _column(genome, "connections", "innovation"):
            if isinstance(innovation, int) and not 0 <= innovation < next_innovation:
                raise _fail(
                    f"{name} connection innovation",
                    innovation,
                    f"is not in [0, {where}.next_innovation)",
                )


def _node_ids(genome: Any) -> list[Any]:
    return _column(genome, "nodes", "id")


def _column(genome: Any, genes: str, key: str) -> list[Any]:
    """One field of a genome's nodes or connections as written, in rows (version 1) or
    columns (version 2); what is not an id is left to the genome's own validation."""
    items = genome.get(genes) if isinstance(genome, dict) else None
    if isinstance(items, dict):
        values = items.get(key)
        return values if isinstance(values, list) else []
    if isinstance(items, list):
        return [item.get(key) for item in items if isinstance(item, dict)]
    return []


def _validate_metrics(rows: list[Any], fields: Sequence[str], reproductions: int) -> None:
    if not rows:
        raise CheckpointError("metrics: no rows (a run records one at its start)")
    for i, row in enumerate(rows):
        if not isinstance(row, dict):
            raise _fail(f"metrics[{i}]", row, "is not a row of named values")
        missing = [f for f in fields if f not in row]
        if missing:
            raise CheckpointError(f"metrics[{i}]: missing field {missing[0]!r}")
        if "reproduction" in row:
            _count(row["reproduction"], f"metrics[{i}].reproduction", 0, reproductions)


def check_checkpoint(path: Path, data: dict[str, Any], metrics_fields: Sequence[str]) -> None:
    """The whole checkpoint is consistent, and it belongs to its directory's `config.toml`
    when there is one (the resolved configs compared), before anything is built from it."""
    try:
        validate_checkpoint(data, metrics_fields)
    except CheckpointError as exc:
        raise CheckpointError(f"{path}: {exc}") from None
    beside = path.parent / "config.toml"
    if not beside.is_file():  # a checkpoint saved on its own (the API); every run dir has one
        return
    try:
        expected = config_from_dict(with_added_keys(read_toml(beside)))
    except ConfigError as exc:
        raise CheckpointError(f"{beside}: not a valid config ({exc})") from None
    if config_from_dict(with_added_keys(data["config"])).to_dict() != expected.to_dict():
        raise CheckpointError(
            f"{path}: its config does not match {beside} (another experiment's checkpoint, or "
            "an edited config); resume refuses to mix them"
        )


@contextmanager
def refused_as_corrupt(where: str | Path) -> Iterator[None]:
    """Building a run or population from checkpoint data: whatever the data breaks on (a
    missing key, a wrong type, an invalid genome or config) becomes one CheckpointError line
    naming the file."""
    try:
        yield
    except ConfigError as exc:
        raise CheckpointError(f"{where}: the config inside is not valid ({exc})") from None
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        raise CheckpointError(f"{where}: checkpoint is incomplete or corrupt ({exc!r})") from None
    except CheckpointError:
        raise
    except Exception as exc:  # an invalid genome inside, for instance
        raise CheckpointError(f"{where}: checkpoint holds invalid data ({exc})") from None
