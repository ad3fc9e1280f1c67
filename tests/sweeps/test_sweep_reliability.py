"""Sweeps fail in one line and leave nothing running (issue 12, "What must hold" 2 and 5)."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

import rtneat
from rtneat.errors import CheckpointError, ConfigError
from rtneat.sweeps import results
from rtneat.sweeps.results import RESULTS_FILE, ResultsDB
from rtneat.sweeps.sweep import parent_alive, plan_sweep

ENV = {**os.environ, "PYTHONPATH": str(Path(rtneat.__file__).parents[1]), "RTNEAT_NO_NUMBA": "1"}


def test_a_game_experiment_is_refused_before_any_work():
    with pytest.raises(ConfigError, match="game-circle-100: task.type 'game' runs in real time"):
        plan_sweep(["xor3", "game-circle-100"], 2)


def test_another_programs_sqlite_file_is_refused_naming_it_and_left_untouched(tmp_path):
    path = tmp_path / RESULTS_FILE
    with sqlite3.connect(path) as conn:
        conn.execute("CREATE TABLE users (name TEXT)")
    before = path.read_bytes()
    with pytest.raises(CheckpointError, match=r"results.sqlite: an SQLite file of another program"):
        ResultsDB(path)
    assert path.read_bytes() == before


CREATE_AND_READ = """
import sys
from pathlib import Path
from rtneat.sweeps.results import ResultsDB
for i in range(int(sys.argv[2])):
    with ResultsDB(Path(sys.argv[1]) / f"{i}.sqlite") as db:
        db.recorded_keys()
"""


def test_files_opened_while_another_process_creates_them_are_never_taken_as_foreign(tmp_path):
    """Two processes open the same new results files at once (a sweep writing, a report or a
    test reading): the schema is made in one transaction, so neither sees half of it."""
    count = 40
    command = [sys.executable, "-c", CREATE_AND_READ, str(tmp_path), str(count)]
    racers = [subprocess.Popen(command, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    errors = [racer.communicate(timeout=120)[1] for racer in racers]
    assert [racer.returncode for racer in racers] == [0, 0], errors
    assert len(list(tmp_path.glob("*.sqlite"))) == count


def test_a_results_file_locked_too_long_is_one_line(tmp_path, monkeypatch):
    monkeypatch.setattr(results, "LOCK_TIMEOUT_S", 0.2)
    path = tmp_path / RESULTS_FILE
    ResultsDB(path).close()
    holder = sqlite3.connect(path, isolation_level=None)
    holder.execute("BEGIN EXCLUSIVE")
    try:
        with pytest.raises(CheckpointError, match="locked by another process for more than"):
            with ResultsDB(path) as db:
                db.record(("x", 1, "h"), {"run": {"reproductions": 1}}, {}, [], "0")
    finally:
        holder.execute("ROLLBACK")
        holder.close()


def _descendants(root: int) -> set[int]:
    """Every live process below `root` (walking /proc's parent links)."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(entry.name))
    found: set[int] = set()
    todo = [root]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


@pytest.mark.parametrize("kill", [signal.SIGKILL, signal.SIGTERM])
def test_killing_a_local_sweep_leaves_no_process_behind(tmp_path, kill):
    sweep = subprocess.Popen(
        [sys.executable, "-m", "rtneat", "sweep", "xor2-connected", "--seeds", "4", "--workers",
         "2", "--out", str(tmp_path), "--quiet", "--set", "run.reproductions=1000000",
         "--set", "run.stop_fitness=2"],
        env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    spawned: set[int] = set()
    try:
        deadline = time.monotonic() + 90
        while len(spawned) < 3 and time.monotonic() < deadline:  # forkserver + 2 workers at least
            spawned |= _descendants(sweep.pid)
            time.sleep(0.2)
        assert len(spawned) >= 3, f"the sweep started only {spawned}"
        time.sleep(1.0)
        spawned |= _descendants(sweep.pid)
        sweep.send_signal(kill)
        sweep.wait(timeout=30)
        deadline = time.monotonic() + 20
        while any(parent_alive(pid) for pid in spawned) and time.monotonic() < deadline:
            time.sleep(0.2)
        survivors = [pid for pid in spawned if parent_alive(pid)]
        assert not survivors, f"still running after the sweep died: {survivors}"
    finally:
        for pid in spawned | {sweep.pid}:  # only what this test started
            if parent_alive(pid):
                os.kill(pid, signal.SIGKILL)
