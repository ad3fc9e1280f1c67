"""Nothing good is destroyed: overwrite swaps in a new run only at its first checkpoint, one
writer at a time, unique temp names, leftovers removed (issue 12, "What must hold" 3)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

import rtneat
from rtneat.errors import FitnessError, OutputError
from rtneat.experiments.runner import EarlierRunKept, Run, run_experiment
from rtneat.io.jsonio import atomic_path, is_temp_name, write_text
from rtneat.io.rundir import RunDirectory, exchange, locked

ENV = {**os.environ, "PYTHONPATH": str(Path(rtneat.__file__).parents[1]), "RTNEAT_NO_NUMBA": "1"}


def _snapshot(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in directory.iterdir() if p.is_file()}


class Boom(RuntimeError):
    pass


def failing_at(monkeypatch, reproduction: int, error: type[BaseException] = Boom) -> None:
    """Runs evolve up to `reproduction`, then fail with `error` (a failure mid-run)."""
    evolve = Run._evolve_compiled

    def failing(run: Run, until: int) -> None:
        if run.reproductions >= reproduction:
            raise error(f"failed at {run.reproductions}")
        evolve(run, min(until, reproduction))

    monkeypatch.setattr(Run, "_evolve_compiled", failing)


def test_an_overwrite_that_fails_before_its_first_checkpoint_keeps_the_earlier_run(
    tmp_path, tiny_config, monkeypatch
):
    out = tmp_path / "run"
    run_experiment(tiny_config, 1, out)
    before = _snapshot(out)
    failing_at(monkeypatch, 10)
    with pytest.raises(Boom):
        run_experiment(tiny_config, 2, out, overwrite=True)
    assert _snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no staging left


def test_an_overwrite_replaces_the_earlier_run_once_it_checkpoints(
    tmp_path, tiny_config, monkeypatch
):
    out = tmp_path / "run"
    run_experiment(tiny_config, 1, out)
    failing_at(monkeypatch, 60)
    with pytest.raises(Boom):  # checkpoint_every is 50: swapped in at 50, fails at 60
        run_experiment(tiny_config, 2, out, overwrite=True)
    assert json.loads((out / "checkpoint.json").read_text())["seed"] == 2
    assert not (out / "summary.json").exists()  # a failed run never looks finished
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_an_overwrite_interrupted_before_its_first_checkpoint_keeps_the_earlier_run(
    tmp_path, tiny_config, monkeypatch
):
    out = tmp_path / "run"
    run_experiment(tiny_config, 1, out)
    before = _snapshot(out)
    failing_at(monkeypatch, 1, KeyboardInterrupt)
    with pytest.raises(EarlierRunKept):
        run_experiment(tiny_config, 2, out, overwrite=True)
    assert _snapshot(out) == before


def test_a_fresh_run_that_fails_leaves_no_directory(tmp_path, tiny_config, monkeypatch):
    out = tmp_path / "fresh"
    failing_at(monkeypatch, 5)
    with pytest.raises(Boom):
        run_experiment(tiny_config, 1, out)
    assert not out.exists()


def test_a_fresh_run_that_fails_after_a_checkpoint_keeps_it_and_says_how_to_continue(
    tmp_path, tiny_config, monkeypatch
):
    out = tmp_path / "fresh"
    straight = run_experiment(tiny_config, 1, tmp_path / "straight")
    failing_at(monkeypatch, 60, FitnessError)  # checkpoint_every is 50
    with pytest.raises(FitnessError) as caught:
        run_experiment(tiny_config, 1, out)
    message = str(caught.value)
    assert "failed at 60" in message and f"continue: rtneat resume {out}" in message
    assert "\n" not in message
    assert json.loads((out / "checkpoint.json").read_text())["population"]
    assert not (out / "summary.json").exists()
    monkeypatch.undo()
    resumed = Run.from_checkpoint(out / "checkpoint.json")
    assert resumed.reproductions == 50
    resumed.advance(tiny_config.run.reproductions)
    assert resumed.best_genome == straight.best_genome


def test_a_failure_of_another_kind_after_a_checkpoint_keeps_the_run_too(
    tmp_path, tiny_config, monkeypatch
):
    out = tmp_path / "fresh"
    failing_at(monkeypatch, 60)
    with pytest.raises(Boom) as caught:
        run_experiment(tiny_config, 1, out)
    assert any("rtneat resume" in note for note in caught.value.__notes__)
    assert (out / "checkpoint.json").is_file() and (out / "config.toml").is_file()


def test_a_run_refused_the_lock_of_a_directory_it_saw_new_does_not_remove_it(tmp_path, monkeypatch):
    """Two `rtneat run --out D` on a new D: the one refused the lock touches nothing."""
    from contextlib import ExitStack

    from typer.testing import CliRunner

    from rtneat.cli import app

    out = tmp_path / "new"
    enter = RunDirectory.__enter__
    with ExitStack() as other_run:

        def racing(self: RunDirectory) -> RunDirectory:
            # The other run creates D and takes its lock after this one checked D was new.
            other_run.enter_context(locked(out))
            (out / "config.toml").write_text("the other run's")
            return enter(self)

        monkeypatch.setattr(RunDirectory, "__enter__", racing)
        result = CliRunner().invoke(
            app, ["run", "xor2-connected", "--out", str(out), "--quiet",
                  "--set", "run.reproductions=20", "--set", "population.size=12"],
        )  # fmt: skip
        assert result.exit_code == 2, result.output
        assert "another rtneat process is writing" in result.output
        assert (out / "config.toml").read_text() == "the other run's"


def test_a_game_refused_the_lock_does_not_remove_the_directory(tmp_path):
    out = tmp_path / "game"
    with locked(out):
        (out / "metrics.csv").write_text("the other game's")
        with pytest.raises(OutputError):
            with locked(out, discard_on_failure=True):
                pass
        assert (out / "metrics.csv").read_text() == "the other game's"
    with pytest.raises(Boom):
        with locked(tmp_path / "mine", discard_on_failure=True):
            raise Boom
    assert not (tmp_path / "mine").exists()  # created and locked by this call: removed


def test_a_second_writer_of_the_same_directory_is_refused(tmp_path):
    with locked(tmp_path / "run"):
        with pytest.raises(OutputError, match="another rtneat process is writing"):
            with locked(tmp_path / "run"):
                pass
        with pytest.raises(OutputError, match="another rtneat process is writing"):
            with RunDirectory(tmp_path / "run", ["config.toml"], False, ""):
                pass
    with locked(tmp_path / "run"):  # released with the block
        pass


def test_two_cli_runs_into_one_directory_never_both_write_it(tmp_path):
    out = tmp_path / "run"
    args = ["--set", "run.reproductions=100000", "--set", "run.stop_fitness=2", "--quiet"]
    first = subprocess.Popen(
        [sys.executable, "-m", "rtneat", "run", "xor2-connected", "--out", str(out), *args],
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        while not (out / "config.toml").exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        second = subprocess.run(
            [sys.executable, "-m", "rtneat", "run", "xor2-connected", "--out", str(out), *args],
            env=ENV,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert second.returncode == 2
        assert len(second.stderr.strip().splitlines()) == 1
        assert "already holds a run" in second.stderr or "another rtneat process" in second.stderr
        forced = subprocess.run(
            [sys.executable, "-m", "rtneat", "run", "xor2-connected", "--out", str(out), *args,
             "--overwrite"],
            env=ENV,
            capture_output=True,
            text=True,
            timeout=60,
        )  # fmt: skip
        assert forced.returncode == 2 and "another rtneat process" in forced.stderr
    finally:
        first.kill()
        first.wait(timeout=30)


def test_temp_names_are_unique_and_leftovers_are_removed_by_the_next_writer(tmp_path):
    with atomic_path(tmp_path / "a.png") as one, atomic_path(tmp_path / "a.png") as two:
        assert one != two and is_temp_name(one.name) and one.name.endswith(".png")
        one.write_bytes(b"1")
        two.write_bytes(b"2")
    assert (tmp_path / "a.png").read_bytes() in (b"1", b"2")
    (tmp_path / ".checkpoint.json.abc123.tmp").write_text("{")
    (tmp_path / ".metrics.csv.tmp").write_text("")
    write_text(tmp_path / "keep.txt", "kept")
    with locked(tmp_path):
        pass
    assert sorted(p.name for p in tmp_path.iterdir()) == [".lock", "a.png", "keep.txt"]


def test_exchange_swaps_two_directories(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a" / "x").write_text("a")
    (tmp_path / "b" / "x").write_text("b")
    exchange(tmp_path / "a", tmp_path / "b")
    assert (tmp_path / "a" / "x").read_text() == "b" and (tmp_path / "b" / "x").read_text() == "a"
