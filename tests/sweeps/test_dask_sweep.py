"""`rtneat sweep --scheduler`: a real loopback Dask cluster, a worker killed mid-sweep."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import asdict
from pathlib import Path

import pytest

pytest.importorskip("distributed", reason="the Dask sweep needs the optional rtneat[dask] extra")

import rtneat  # noqa: E402
from rtneat.experiments.registry import load_experiment  # noqa: E402
from rtneat.experiments.runner import run_experiment  # noqa: E402
from rtneat.sweeps.cluster import check_worker_versions  # noqa: E402
from rtneat.sweeps.results import RESULTS_FILE, ResultsDB  # noqa: E402
from rtneat.sweeps.sweep import SweepError  # noqa: E402

SRC = Path(rtneat.__file__).resolve().parents[1]
DASK = Path(sys.executable).with_name("dask")
EXPERIMENTS = ["xor2-connected", "vector-agents"]
OVERRIDES = ["run.reproductions=1500"]  # ~0.5 s a run: a kill lands inside one
SEEDS = 3
STARTUP_S = 40.0


def child_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(SRC), env.get("PYTHONPATH")]))
    return env


def start(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    """A server in its own process group, so stopping it stops its children (the nanny's)."""
    with log.open("wb") as out:
        return subprocess.Popen(
            args, env=child_env(), stdout=out, stderr=subprocess.STDOUT, start_new_session=True
        )


def stop(process: subprocess.Popen[bytes]) -> None:
    if process.poll() is None:
        try:
            os.killpg(process.pid, signal.SIGTERM)
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=10)
        except ProcessLookupError:
            pass


def wait_for_file(path: Path, process: subprocess.Popen[bytes], log: Path) -> None:
    deadline = time.monotonic() + STARTUP_S
    while not path.exists():
        assert process.poll() is None, log.read_text()
        assert time.monotonic() < deadline, f"no {path.name} after {STARTUP_S} s"
        time.sleep(0.1)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, list]]:
    """One scheduler and two single-thread workers on 127.0.0.1, random ports; always torn down."""
    from distributed import Client

    root = tmp_path_factory.mktemp("dask")
    scheduler_file = root / "scheduler.json"
    local = ["--host", "127.0.0.1", "--dashboard-address", "127.0.0.1:0"]
    processes: list[subprocess.Popen[bytes]] = []
    try:
        log = root / "scheduler.log"
        scheduler = start(
            [str(DASK), "scheduler", *local, "--port", "0", "--idle-timeout", "300"]
            + ["--scheduler-file", str(scheduler_file)],
            log,
        )
        processes.append(scheduler)
        wait_for_file(scheduler_file, scheduler, log)
        for i in range(2):
            worker = [str(DASK), "worker", "--scheduler-file", str(scheduler_file), *local]
            worker += ["--nworkers", "1", "--nthreads", "1", "--death-timeout", "60"]
            worker += ["--local-directory", str(root / f"worker{i}")]
            processes.append(start(worker, root / f"worker{i}.log"))
        address = json.loads(scheduler_file.read_text())["address"]
        with Client(address, timeout=STARTUP_S, set_as_default=False) as client:
            client.wait_for_workers(2, timeout=STARTUP_S)
        yield address, processes[1:]
    finally:
        for process in reversed(processes):
            stop(process)


def test_a_worker_of_another_version_is_refused(cluster: tuple[str, list]) -> None:
    from distributed import Client

    address, _ = cluster
    with Client(address, timeout=STARTUP_S, set_as_default=False) as client:
        assert set(check_worker_versions(client).values()) == {rtneat.__version__}
        with pytest.raises(SweepError, match="version mismatch: this client has 0.0-other"):
            check_worker_versions(client, expected="0.0-other")


def count_runs(db_path: Path) -> int:
    if not db_path.exists():
        return 0
    with ResultsDB(db_path) as db:
        return len(db.recorded_keys())


def kill_a_busy_worker(address: str, ours: set[int]) -> str:
    """SIGKILL (with its nanny) a worker that is running a task; returns that task's key."""
    from distributed import Client

    with Client(address, timeout=STARTUP_S, set_as_default=False) as client:
        deadline = time.monotonic() + 30
        while not (busy := {a: k for a, k in client.processing().items() if k}):
            assert time.monotonic() < deadline, "no worker is running a task"
            time.sleep(0.01)
        addr, keys = next(iter(busy.items()))
        group = os.getpgid(client.run(os.getpid, workers=[addr])[addr])
        assert group in ours  # end only a process this test started
        os.killpg(group, signal.SIGKILL)
        return str(keys[0])


def test_sweep_on_dask_survives_a_killed_worker_and_records_each_run_once(
    cluster: tuple[str, list], tmp_path: Path
) -> None:
    address, workers = cluster
    out = tmp_path / "sweep"
    sets = [a for o in OVERRIDES for a in ("--set", o)]
    command = [sys.executable, "-m", "rtneat", "sweep", *EXPERIMENTS, "--seeds", str(SEEDS), *sets]
    command += ["--out", str(out), "--scheduler", address, "--quiet"]
    sweep = subprocess.Popen(
        command, env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        deadline = time.monotonic() + 60
        while count_runs(out / RESULTS_FILE) < 1 and time.monotonic() < deadline:
            assert sweep.poll() is None, sweep.communicate()
            time.sleep(0.02)
        killed_key = kill_a_busy_worker(address, {w.pid for w in workers})
        at_kill = count_runs(out / RESULTS_FILE)
        stdout, stderr = sweep.communicate(timeout=120)
    finally:
        if sweep.poll() is None:
            sweep.kill()
            sweep.wait(timeout=10)
    assert sweep.returncode == 0, stderr
    assert at_kill < len(EXPERIMENTS) * SEEDS, "the worker was killed after the sweep had ended"
    assert f"{len(EXPERIMENTS) * SEEDS} new" in stdout
    assert killed_key.startswith("rtneat-run-")  # the run it held was rerun: all are recorded

    with ResultsDB(out / RESULTS_FILE) as db:
        records = db.runs()
    assert sorted((r.experiment, r.seed) for r in records) == sorted(
        (name, seed) for name in EXPERIMENTS for seed in range(1, SEEDS + 1)
    )
    for record in records:
        run = run_experiment(load_experiment(record.experiment, OVERRIDES), record.seed)
        expected = asdict(run.summary())
        del expected["wall_s"]
        got = {k: getattr(record, k) for k in expected}
        assert got == expected
        assert record.metrics == run.metrics


def test_a_gymnasium_run_on_the_cluster_gives_the_bits_of_one_run_here(
    cluster: tuple[str, list],
) -> None:
    """`evaluation.scheduler`: the cluster's workers play the batch's episodes."""
    pytest.importorskip("gymnasium", reason="a gym task needs the optional rtneat[gym] extra")
    address, _ = cluster
    values = {"task.type": "gymnasium", "task.env_id": "CartPole-v1", "population.size": 12,
              "population.min_lifetime": 4.0, "run.reproductions": 24, "evaluation.batch": 4}  # fmt: skip
    config = rtneat.load_config("xor2-connected", values)
    on_cluster = rtneat.load_config("xor2-connected", {**values, "evaluation.scheduler": address})
    assert config.digest() == on_cluster.digest()  # where it runs is not what it is
    here, there = rtneat.run(config, seed=3), rtneat.run(on_cluster, seed=3)
    assert here.metrics == there.metrics and here.best == there.best
    assert here.reproductions == 24
