"""`rtneat sweep`: each pair recorded once, even across a SIGKILL, equal to standalone runs."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from dataclasses import asdict
from pathlib import Path

import pytest

import rtneat
from rtneat.analysis.report import write_report
from rtneat.errors import CheckpointError
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import run_experiment
from rtneat.sweeps.results import RESULTS_FILE, ResultsDB
from rtneat.sweeps.sweep import SweepError, execute_run, plan_sweep

SRC = Path(rtneat.__file__).resolve().parents[1]
EXPERIMENTS = ["xor2-connected", "vector-agents"]
OVERRIDES = ["run.reproductions=600"]  # long enough (~0.2 s a run) for a kill to land mid-sweep
SEEDS = 3


def rtneat_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "rtneat", *args]


def child_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(SRC), env.get("PYTHONPATH")]))
    return env


def sweep_args(out: Path) -> list[str]:
    sets = [a for o in OVERRIDES for a in ("--set", o)]
    return ["sweep", *EXPERIMENTS, "--seeds", str(SEEDS), *sets, "--out", str(out), "--quiet"]


def count_runs(db_path: Path) -> int:
    if not db_path.exists():
        return 0
    with sqlite3.connect(db_path, timeout=5) as conn:
        try:
            return conn.execute("SELECT count(*) FROM runs").fetchone()[0]
        except sqlite3.OperationalError:  # the schema is not created yet
            return 0


def standalone(name: str, seed: int) -> tuple[dict, list[dict]]:
    run = run_experiment(load_experiment(name, OVERRIDES), seed)
    summary = asdict(run.summary())
    summary.pop("wall_s")
    return summary, run.metrics


def test_sweep_killed_with_sigkill_then_resumed_records_each_run_once_equal_to_standalone(
    tmp_path: Path,
) -> None:
    out = tmp_path / "sweep"
    db_path = out / RESULTS_FILE
    # One worker, so the runs finish one by one and the kill lands between the first and the last.
    child = subprocess.Popen(
        rtneat_command(*sweep_args(out), "--workers", "1"),
        env=child_env(),
        start_new_session=True,  # its own process group: the kill takes the pool's workers too
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 20
        while count_runs(db_path) < 1 and child.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert child.poll() is None, child.communicate()
        os.killpg(child.pid, signal.SIGKILL)
        child.wait(timeout=10)
    finally:
        if child.poll() is None:
            os.killpg(child.pid, signal.SIGKILL)
            child.wait(timeout=10)
    at_kill = count_runs(db_path)
    assert 1 <= at_kill < len(EXPERIMENTS) * SEEDS

    resumed = subprocess.run(
        rtneat_command(*sweep_args(out)),
        env=child_env(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert resumed.returncode == 0, resumed.stderr
    assert f"{len(EXPERIMENTS) * SEEDS - at_kill} new, {at_kill} already there" in resumed.stdout

    with ResultsDB(db_path) as db:
        records = db.runs()
    assert sorted((r.experiment, r.seed) for r in records) == sorted(
        (name, seed) for name in EXPERIMENTS for seed in range(1, SEEDS + 1)
    )
    for record in records:
        summary, metrics = standalone(record.experiment, record.seed)
        assert {
            "experiment": record.experiment,
            "seed": record.seed,
            "solved": record.solved,
            "reproductions": record.reproductions,
            "best_fitness": record.best_fitness,
        } == summary
        assert record.metrics == metrics
        assert record.config_hash == load_experiment(record.experiment, OVERRIDES).digest()

    again = subprocess.run(
        rtneat_command(*sweep_args(out)),
        env=child_env(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert again.returncode == 0 and "0 new, 6 already there" in again.stdout
    assert count_runs(db_path) == len(EXPERIMENTS) * SEEDS

    report = write_report(out)
    first = report.read_text()
    assert write_report(out).read_text() == first  # deterministic
    assert (out / "fitness.png").stat().st_size > 0 and (out / "reproductions.png").exists()
    assert "xor2-connected" in first and "vector-agents" in first


def test_a_bad_experiment_exits_2_before_any_work(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    for bad in (["no-such-experiment"], ["xor3", "--set", "run.no_such_key=1"]):
        result = subprocess.run(
            rtneat_command("sweep", *bad, "--seeds", "2", "--out", str(out)),
            env=child_env(),
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert result.returncode == 2, result.stderr
        assert "error:" in result.stderr and "Traceback" not in result.stderr
        assert not out.exists()


def test_a_changed_set_is_a_different_run() -> None:
    (a,) = plan_sweep(["xor3"], 1, 5, ["run.reproductions=100"])
    (b,) = plan_sweep(["xor3"], 1, 5, ["run.reproductions=200"])
    assert (a.experiment, a.seed) == (b.experiment, b.seed) == ("xor3", 5)
    assert a.key != b.key


def test_the_same_experiment_named_twice_runs_once() -> None:
    tasks = plan_sweep(["xor3", "xor3"], 2, 1)
    assert [(t.experiment, t.seed) for t in tasks] == [("xor3", 1), ("xor3", 2)]


def test_a_run_row_is_never_written_without_its_metrics(tmp_path: Path) -> None:
    config = load_experiment("xor3").to_dict()
    summary = {"solved": False, "reproductions": 10, "best_fitness": 0.5, "wall_s": 0.1}
    key = ("xor3", 1, "abc")
    with ResultsDB(tmp_path / RESULTS_FILE) as db:
        with pytest.raises(CheckpointError):
            db.record(key, config, summary, [{"reproduction": 0}], "0")  # a broken metrics row
        assert db.recorded_keys() == {}
        good = {f: 0 for f in ("reproduction", "species", "best_nodes", "best_connections")}
        good |= {"best_fitness": 0.5, "mean_fitness": 0.1, "threshold": 1.0}
        assert db.record(key, config, summary, [good], "0") is True
        assert db.record(key, config, summary, [good], "0") is False  # UNIQUE: never twice
        assert len(db.runs()) == 1 and len(db.runs()[0].metrics) == 1


def test_a_local_sweep_never_imports_dask(tmp_path: Path) -> None:
    code = (
        "import sys; from pathlib import Path\n"
        "from rtneat.sweeps.sweep import LocalPool, plan_sweep, run_sweep\n"
        "tasks = plan_sweep(['vector-agents'], 1, 1, ['run.reproductions=20'])\n"
        f"print(run_sweep(tasks, Path({str(tmp_path)!r}), LocalPool(1)).line())\n"
        "assert 'dask' not in sys.modules and 'distributed' not in sys.modules\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], env=child_env(), capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 0, result.stderr


def test_a_corrupt_results_file_is_a_clear_error(tmp_path: Path) -> None:
    (tmp_path / RESULTS_FILE).write_bytes(b"not a database at all" * 100)
    result = subprocess.run(
        rtneat_command("sweep", "vector-agents", "--seeds", "1", "--out", str(tmp_path)),
        env=child_env(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2 and "not a readable rtneat results file" in result.stderr


def test_a_worker_of_another_version_refuses_the_run() -> None:
    config = load_experiment("vector-agents").to_dict()
    with pytest.raises(SweepError, match="this worker has rtneat"):
        execute_run(config, 1, expected_version="0.0-other")


def test_scheduler_without_dask_installed_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    from rtneat.sweeps.cluster import DaskCluster

    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(SweepError, match=r"rtneat\[dask\]"):
        with DaskCluster("tcp://127.0.0.1:1"):
            pass


def test_a_scheduler_address_without_a_port_is_a_config_error() -> None:
    from rtneat.errors import ConfigError
    from rtneat.sweeps.cluster import check_address

    assert check_address("tcp://127.0.0.1:8786") == "tcp://127.0.0.1:8786"
    assert check_address("10.0.0.5:8786") == "10.0.0.5:8786"
    for bad in ("foo", "tcp://host", "tcp://127.0.0.1:99999", ":8786"):
        with pytest.raises(ConfigError, match="--scheduler"):
            check_address(bad)
