"""Versioned JSON files: genomes (`rtneat.genome`) and checkpoints (`rtneat.checkpoint` v1).

A genome is written one of two ways, and both load: version 1, a list of node genes and a list
of connection genes, one object each (genome files, `best.json`); version 2, the same fields
as columns, one list per field (the genomes inside checkpoints, written from a store's row
without building a `Genome`: a checkpoint holds every agent's genome and is written every
`checkpoint_every` reproductions, and columns are several times faster to write).

Loading checks the format tag, the version, the schema and the genome invariants, and refuses a
bad or truncated file with one line naming the file and the problem. Writes are atomic (a temp
file renamed into place), so an interrupted run never leaves a half-written file.
"""

from __future__ import annotations

import json
import math
import os
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rtneat.errors import CheckpointError, InvalidGenomeError
from rtneat.genome import genome as edge
from rtneat.genome.genes import ConnectionGene, NodeGene, NodeType
from rtneat.genome.genome import validate_genome
from rtneat.genome.store import ACTIVATION_NAMES, NODE_TYPES, GenomeStore
from rtneat.io.checkpoint import sealed_text, verify_digest

if TYPE_CHECKING:
    from rtneat.network.network import Network

GENOME_FORMAT = "rtneat.genome"
CHECKPOINT_FORMAT = "rtneat.checkpoint"
VERSION = 1
COLUMNS = 2  # a genome's version in columns
NODE_FIELDS = ("id", "type", "activation", "response")
CONNECTION_FIELDS = ("innovation", "in", "out", "weight", "enabled")
TMP = ".tmp"


class Genome(edge.Genome):
    """`rtneat.Genome`: the edge form (`genome.genome.Genome`) with a user's conveniences, its
    JSON file and its network. They live here, in the layer of files (and the network's, below
    it), so the genome layer imports neither. Every genome the public API hands out is one:
    `genome_from_dict` and `Genome.load` make them, `Population.genome` and `Result.best` give
    them, and `copy()` keeps the class."""

    __slots__ = ()

    @classmethod
    def of(cls, genome: edge.Genome) -> Genome:
        """`genome` (any edge-form genome) as an `rtneat.Genome`, sharing its immutable genes."""
        return cls(dict(genome.nodes), dict(genome.connections), genome.mode, genome.fitness)

    @classmethod
    def load(cls, path: str | Path) -> Genome:
        """A genome from its JSON file (`best.json`); CheckpointError if it is not one."""
        return load_genome(Path(path))

    def save(self, path: str | Path) -> None:
        """Write the genome as JSON (the format of `best.json`), atomically."""
        save_genome(Path(path), self)

    def network(self) -> Network:
        """The genome's network: `network().activate(rows)`, `(n, inputs)` → `(n, outputs)`."""
        from rtneat.network.network import Network

        return Network.from_genome(self)


def genome_to_dict(genome: edge.Genome) -> dict[str, Any]:
    return {
        "format": GENOME_FORMAT,
        "version": VERSION,
        "mode": genome.mode,
        "nodes": [
            {"id": n.id, "type": str(n.type), "activation": n.activation, "response": n.response}
            for n in genome.nodes.values()
        ],
        "connections": [
            {
                "innovation": c.innovation,
                "in": c.in_node,
                "out": c.out_node,
                "weight": c.weight,
                "enabled": c.enabled,
            }
            for c in genome.connections.values()
        ],
        "fitness": genome.fitness,
    }


def row_to_columns(store: GenomeStore, row: int, mode: str) -> dict[str, Any]:
    """The genome in a store's row in its column form (version 2): the content of
    `genome_to_dict(get_genome(store, row, mode))`, one list per field."""
    n, m = int(store.conn_count[row]), int(store.node_count[row])
    fitness = float(store.fitness[row])
    return {
        "format": GENOME_FORMAT,
        "version": COLUMNS,
        "mode": mode,
        "nodes": {
            "id": store.node_id[row, :m].tolist(),
            "type": [str(NODE_TYPES[t]) for t in store.node_type[row, :m].tolist()],
            "activation": [ACTIVATION_NAMES[a] for a in store.node_act[row, :m].tolist()],
            "response": store.node_resp[row, :m].tolist(),
        },
        "connections": {
            "innovation": store.inn[row, :n].tolist(),
            "in": store.src[row, :n].tolist(),
            "out": store.dst[row, :n].tolist(),
            "weight": store.weight[row, :n].tolist(),
            "enabled": store.enabled[row, :n].tolist(),
        },
        "fitness": None if math.isnan(fitness) else fitness,
    }


def _columns_to_rows(data: dict[str, Any]) -> dict[str, Any]:
    """A version 2 genome (columns) as version 1 (rows), for the one parser and validator."""
    rows = {**data, "version": VERSION}
    for key, fields in (("nodes", NODE_FIELDS), ("connections", CONNECTION_FIELDS)):
        table = _require(data, key, dict, "genome")
        columns = [_require(table, name, list, key) for name in fields]
        for name, column in zip(fields, columns, strict=True):
            if len(column) != len(columns[0]):
                raise InvalidGenomeError(
                    f"{key}.{name}: {len(column)} entries, but {key}.{fields[0]} has"
                    f" {len(columns[0])}"
                )
        rows[key] = [
            dict(zip(fields, values, strict=True)) for values in zip(*columns, strict=True)
        ]
    return rows


def _require(data: Any, key: str, kinds: type | tuple[type, ...], where: str) -> Any:
    if not isinstance(data, dict) or key not in data:
        raise InvalidGenomeError(f"{where}: missing field {key!r}")
    value = data[key]
    if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in _tuple(kinds)):
        raise InvalidGenomeError(f"{where}.{key}: {value!r} has the wrong type")
    return value


def _tuple(kinds: type | tuple[type, ...]) -> tuple[type, ...]:
    return kinds if isinstance(kinds, tuple) else (kinds,)


def genome_from_dict(data: Any) -> Genome:
    """Parse and validate a genome dict; raises InvalidGenomeError naming the bad field."""
    if not isinstance(data, dict):
        raise InvalidGenomeError("a genome must be a JSON object")
    if data.get("format") != GENOME_FORMAT:
        raise InvalidGenomeError(f"format is {data.get('format')!r}, expected {GENOME_FORMAT!r}")
    if data.get("version") == COLUMNS:
        data = _columns_to_rows(data)
    if data.get("version") != VERSION:
        raise InvalidGenomeError(
            f"version {data.get('version')!r} is not supported (expected 1, or 2: columns)"
        )
    mode = _require(data, "mode", str, "genome")
    nodes: dict[int, NodeGene] = {}
    for i, item in enumerate(_require(data, "nodes", list, "genome")):
        where = f"nodes[{i}]"
        kind = _require(item, "type", str, where)
        if kind not in NodeType.__members__.values():
            raise InvalidGenomeError(f"{where}.type: {kind!r} is not input, bias, output or hidden")
        node_id = _require(item, "id", int, where)
        if node_id in nodes:
            raise InvalidGenomeError(f"{where}.id: node {node_id} appears twice")
        response = float(_require(item, "response", (int, float), where))
        nodes[node_id] = NodeGene(
            node_id, NodeType(kind), _require(item, "activation", str, where), response
        )
    connections: dict[int, ConnectionGene] = {}
    for i, item in enumerate(_require(data, "connections", list, "genome")):
        where = f"connections[{i}]"
        inn = _require(item, "innovation", int, where)
        if inn in connections:
            raise InvalidGenomeError(f"{where}.innovation: {inn} appears twice")
        connections[inn] = ConnectionGene(
            inn,
            _require(item, "in", int, where),
            _require(item, "out", int, where),
            float(_require(item, "weight", (int, float), where)),
            _require(item, "enabled", bool, where),
        )
    fitness = data.get("fitness")
    if fitness is not None and (
        not isinstance(fitness, int | float)
        or isinstance(fitness, bool)
        or not math.isfinite(fitness)
    ):
        raise InvalidGenomeError(f"fitness: {fitness!r} is not a finite number or null")
    genome = Genome(nodes, connections, mode, None if fitness is None else float(fitness))
    validate_genome(genome)
    return genome


@contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A fresh temp path beside `path` (same extension, unique name) that becomes `path` once
    the block ends without error: readers see the old file or the new one, never half of one.

    For writers that take a file name (matplotlib, Pillow); the name ends `.tmp.<ext>` so they
    still see the format, and a leftover from a kill is found by `is_temp_name`.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=TMP + path.suffix)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with open(tmp, "rb") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text(path: Path, text: str) -> None:
    """Write text atomically through a uniquely named temp file in the same directory."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=TMP)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def is_temp_name(name: str) -> bool:
    """A temp file name of `write_text` or `atomic_path` (`.NAME.XXXX.tmp[.ext]`)."""
    return name.startswith(".") and (name.endswith(TMP) or f"{TMP}." in name)


def write_json(path: Path, data: Any) -> None:
    """Write JSON atomically: readers see the old file or the new one, never half of one."""
    write_text(path, json.dumps(data, indent=1, allow_nan=False) + "\n")


def read_json(path: Path, kind: str) -> Any:
    """A JSON file's data, or one CheckpointError line; only a regular file is opened (a FIFO
    or a device would block the read forever, or never end)."""
    try:
        mode = path.stat().st_mode
        if not stat.S_ISREG(mode):
            what = "a directory" if stat.S_ISDIR(mode) else "not a regular file"
            raise CheckpointError(f"{path}: cannot read {kind} ({what})")
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise CheckpointError(
            f"{path}: not a valid {kind} file (not UTF-8, byte {exc.start})"
        ) from None
    except OSError as exc:
        raise CheckpointError(f"{path}: cannot read {kind} ({exc.strerror})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise CheckpointError(
            f"{path}: not a valid {kind} file (corrupt or truncated JSON: {exc})"
        ) from None
    except RecursionError:
        raise CheckpointError(f"{path}: not a valid {kind} file (nested too deeply)") from None


def save_genome(path: Path, genome: edge.Genome) -> None:
    write_json(path, genome_to_dict(genome))


def load_genome(path: Path) -> Genome:
    data = read_json(path, "genome")
    try:
        return genome_from_dict(data)
    except InvalidGenomeError as exc:
        raise CheckpointError(f"{path}: not a valid rtneat genome ({exc})") from None


def save_checkpoint(path: Path, state: dict[str, Any]) -> None:
    """The state with its format tag, experiment name and content digest (`io.checkpoint`)."""
    write_text(path, sealed_text({"format": CHECKPOINT_FORMAT, "version": VERSION, **state}))


def load_checkpoint(path: Path) -> dict[str, Any]:
    """A checkpoint's data once its format, version and digest check out (not yet its state)."""
    data = read_json(path, "checkpoint")
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path}: not an rtneat checkpoint (format tag missing or wrong)")
    if data.get("version") != VERSION:
        raise CheckpointError(
            f"{path}: checkpoint version {data.get('version')!r} is not supported"
        )
    try:
        verify_digest(data)
    except CheckpointError as exc:
        raise CheckpointError(f"{path}: {exc}") from None
    return data
