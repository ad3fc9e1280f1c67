"""The results of a sweep: one SQLite file, one transaction per finished run.

`runs` holds one row per (experiment, seed, config_hash) — UNIQUE, so a run is never recorded
twice — with its summary and the fully resolved config as JSON. `metrics` holds that run's
per-reproduction rows, keyed by the run's id and the row's position (a genome without nodes, a
vector agent, has NULL sizes where the runner writes ""). A run row and its metrics
rows are committed together, so a process killed at any moment (SIGKILL included) leaves either
the whole run or nothing of it. Only one process (the sweep's parent) writes.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from rtneat.errors import CheckpointError
from rtneat.experiments.runfiles import METRICS_FIELDS

RESULTS_FILE = "results.sqlite"
LOCK_TIMEOUT_S = 30.0
SCHEMA_VERSION = 1
RunKey = tuple[str, int, str]  # (experiment, seed, config_hash)

# Column types of the runner's metrics rows, in METRICS_FIELDS order; sizes may be "" (no network).
METRIC_TYPES: dict[str, type] = {
    "reproduction": int,
    "best_fitness": float,
    "mean_fitness": float,
    "species": int,
    "threshold": float,
    "best_nodes": int,
    "best_connections": int,
}
assert tuple(METRIC_TYPES) == METRICS_FIELDS, "results.METRIC_TYPES must follow METRICS_FIELDS"
NULLABLE = frozenset({"best_nodes", "best_connections"})

_SQL_TYPE = {int: "INTEGER", float: "REAL"}

SCHEMA = f"""
CREATE TABLE IF NOT EXISTS meta (
    key TEXT PRIMARY KEY,
    value TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS runs (
    id INTEGER PRIMARY KEY,
    experiment TEXT NOT NULL,
    seed INTEGER NOT NULL,
    config_hash TEXT NOT NULL,
    solved INTEGER NOT NULL CHECK (solved IN (0, 1)),
    reproductions INTEGER NOT NULL,
    best_fitness REAL NOT NULL,
    wall_s REAL NOT NULL,
    budget INTEGER NOT NULL,
    config_json TEXT NOT NULL,
    rtneat_version TEXT NOT NULL,
    recorded_at TEXT NOT NULL,
    UNIQUE (experiment, seed, config_hash)
);
CREATE TABLE IF NOT EXISTS metrics (
    run_id INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
    row INTEGER NOT NULL,
    {
    ", ".join(
        f"{name} {_SQL_TYPE[kind]}{'' if name in NULLABLE else ' NOT NULL'}"
        for name, kind in METRIC_TYPES.items()
    )
},
    PRIMARY KEY (run_id, row)
);
"""


@dataclass(frozen=True)
class RunRecord:
    """One recorded run, as the report reads it back."""

    experiment: str
    seed: int
    config_hash: str
    solved: bool
    reproductions: int
    best_fitness: float
    wall_s: float
    budget: int
    config: dict[str, Any]
    metrics: list[dict[str, Any]]

    @property
    def key(self) -> RunKey:
        return (self.experiment, self.seed, self.config_hash)


def _to_column(name: str, value: Any) -> Any:
    if value == "" and name in NULLABLE:
        return None
    return METRIC_TYPES[name](value)


def _from_column(name: str, value: Any) -> Any:
    return "" if value is None and name in NULLABLE else value


def _metric_row(run_id: int, index: int, row: Mapping[str, Any]) -> tuple[Any, ...]:
    # A generational run's rows also number their generation: reproduction / |P|, kept in the
    # run's config (its `runs` row), so the table keeps one schema for both algorithms.
    row = {name: value for name, value in row.items() if name != "generation"}
    if set(row) != set(METRIC_TYPES):
        raise CheckpointError(f"a metrics row has fields {sorted(row)}, expected {METRICS_FIELDS}")
    return (run_id, index, *(_to_column(name, row[name]) for name in METRIC_TYPES))


class ResultsDB:
    """A sweep's `results.sqlite`: create or open it, record runs, read them back."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            # Autocommit mode: every transaction below is an explicit BEGIN ... COMMIT.
            self.conn = sqlite3.connect(path, isolation_level=None, timeout=LOCK_TIMEOUT_S)
            self._refuse_foreign()
            self.conn.execute("PRAGMA journal_mode=WAL")
            self.conn.execute("PRAGMA synchronous=FULL")
            self.conn.execute("PRAGMA foreign_keys=ON")
            # One transaction: a reader opening the file meanwhile sees no tables or all of
            # them with the schema version, never a half-made file it would take as foreign.
            self.conn.execute("BEGIN IMMEDIATE")
            try:
                self._refuse_foreign()
                for statement in SCHEMA.split(";"):
                    if statement.strip():
                        self.conn.execute(statement)
                self._check_schema_version()
                self.conn.execute("COMMIT")
            except BaseException:
                self.conn.execute("ROLLBACK")
                raise
        except sqlite3.OperationalError as exc:
            raise self._error(exc) from None
        except sqlite3.DatabaseError as exc:
            raise CheckpointError(f"{path}: not a readable rtneat results file ({exc})") from None

    def _error(self, exc: sqlite3.Error) -> CheckpointError:
        if "locked" in str(exc) or "busy" in str(exc):
            return CheckpointError(
                f"{self.path}: locked by another process for more than {LOCK_TIMEOUT_S:.0f} s "
                "(another sweep or a program reading it); try again once it is done"
            )
        return CheckpointError(f"{self.path}: cannot use the results file ({exc})")

    def _refuse_foreign(self) -> None:
        """Another program's SQLite file is refused before anything is written into it."""
        tables = {
            name
            for (name,) in self.conn.execute("SELECT name FROM sqlite_master WHERE type='table'")
        }
        if tables and not {"meta", "runs", "metrics"} <= tables:
            raise CheckpointError(
                f"{self.path}: an SQLite file of another program (tables: "
                f"{', '.join(sorted(tables))}), not rtneat results; choose another --out"
            )

    def _check_schema_version(self) -> None:
        self.conn.execute(
            "INSERT OR IGNORE INTO meta (key, value) VALUES ('schema_version', ?)",
            (str(SCHEMA_VERSION),),
        )
        (found,) = self.conn.execute(
            "SELECT value FROM meta WHERE key = 'schema_version'"
        ).fetchone()
        if found != str(SCHEMA_VERSION):
            raise CheckpointError(
                f"{self.path}: results schema version {found}, this rtneat reads {SCHEMA_VERSION}"
            )

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> ResultsDB:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- writing ---------------------------------------------------------------------------
    def record(
        self,
        key: RunKey,
        config: Mapping[str, Any],
        summary: Mapping[str, Any],
        metrics: Iterable[Mapping[str, Any]],
        rtneat_version: str,
    ) -> bool:
        """Record one finished run and its metrics in one transaction; False if already there."""
        experiment, seed, config_hash = key
        run_row = (
            experiment,
            seed,
            config_hash,
            int(bool(summary["solved"])),
            int(summary["reproductions"]),
            float(summary["best_fitness"]),
            float(summary["wall_s"]),
            int(config["run"]["reproductions"]),
            json.dumps(config, sort_keys=True),
            rtneat_version,
            datetime.now(UTC).isoformat(timespec="seconds"),
        )
        try:
            self.conn.execute("BEGIN IMMEDIATE")
        except sqlite3.OperationalError as exc:
            raise self._error(exc) from None
        try:
            cursor = self.conn.execute(
                "INSERT OR IGNORE INTO runs (experiment, seed, config_hash, solved, reproductions,"
                " best_fitness, wall_s, budget, config_json, rtneat_version, recorded_at)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                run_row,
            )
            if cursor.rowcount == 0:  # recorded already (by another sweep on the same file)
                self.conn.execute("ROLLBACK")
                return False
            run_id = cursor.lastrowid
            assert run_id is not None
            columns = ", ".join(("run_id", "row", *METRIC_TYPES))
            marks = ", ".join("?" * (len(METRIC_TYPES) + 2))
            self.conn.executemany(
                f"INSERT INTO metrics ({columns}) VALUES ({marks})",
                [_metric_row(run_id, i, row) for i, row in enumerate(metrics)],
            )
            self.conn.execute("COMMIT")
        except sqlite3.OperationalError as exc:
            self.conn.execute("ROLLBACK")
            raise self._error(exc) from None
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise
        return True

    # -- reading ---------------------------------------------------------------------------
    def recorded_keys(self) -> dict[RunKey, bool]:
        """Every recorded run's key and whether it solved."""
        rows = self.conn.execute("SELECT experiment, seed, config_hash, solved FROM runs")
        return {(e, s, h): bool(solved) for e, s, h, solved in rows}

    def runs(self) -> list[RunRecord]:
        """All recorded runs with their metrics rows, ordered by experiment, hash and seed."""
        metrics: dict[int, list[dict[str, Any]]] = {}
        names = tuple(METRIC_TYPES)
        for run_id, *values in self.conn.execute(
            f"SELECT run_id, {', '.join(names)} FROM metrics ORDER BY run_id, row"
        ):
            row = {name: _from_column(name, v) for name, v in zip(names, values, strict=True)}
            metrics.setdefault(run_id, []).append(row)
        records = []
        for row in self.conn.execute(
            "SELECT id, experiment, seed, config_hash, solved, reproductions, best_fitness,"
            " wall_s, budget, config_json FROM runs ORDER BY experiment, config_hash, seed"
        ):
            run_id, experiment, seed, config_hash, solved, reps, best, wall_s, budget, cfg = row
            records.append(
                RunRecord(
                    experiment=experiment,
                    seed=seed,
                    config_hash=config_hash,
                    solved=bool(solved),
                    reproductions=reps,
                    best_fitness=best,
                    wall_s=wall_s,
                    budget=budget,
                    config=json.loads(cfg),
                    metrics=metrics.get(run_id, []),
                )
            )
        return records


def open_existing(out_dir: Path) -> ResultsDB:
    """The results file of a finished or running sweep; a clear error when there is none."""
    path = out_dir / RESULTS_FILE
    if not path.is_file():
        raise CheckpointError(
            f"{path}: no sweep results here (run `rtneat sweep ... --out {out_dir}`)"
        )
    return ResultsDB(path)
