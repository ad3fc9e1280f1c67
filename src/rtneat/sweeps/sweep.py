"""Many seeds of many experiments: run every (experiment, seed) pair and record it in SQLite.

The pairs run in worker processes (a local pool, or a Dask cluster with `--scheduler`); only this
process writes `results.sqlite`, one transaction per finished run, so a sweep killed at any moment
loses no finished run and a re-run of the same command skips the pairs already recorded. A run is
identified by (experiment, seed, config hash): a changed `--set` is a different run. A worker runs
exactly `run_experiment(config, seed)` — the same results as `rtneat run` with that seed.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

from rtneat.config import MAX_COUNT, config_from_dict
from rtneat.errors import ConfigError, RtneatError
from rtneat.experiments.problems import check_task
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import run_experiment
from rtneat.sweeps.results import RESULTS_FILE, ResultsDB, RunKey
from rtneat.version import __version__


class SweepError(RtneatError):
    """A sweep cannot start or continue (workers unreachable, died, or of another version)."""


@dataclass(frozen=True)
class SweepTask:
    """One (experiment, seed) pair; the config travels as a plain dict to any worker."""

    experiment: str
    seed: int
    config_hash: str
    config: dict[str, Any] = field(compare=False, repr=False)

    @property
    def key(self) -> RunKey:
        return (self.experiment, self.seed, self.config_hash)

    @property
    def label(self) -> str:
        return f"{self.experiment} seed {self.seed}"


RunOutcome = dict[str, Any]  # {"summary": {...}, "metrics": [...], "rtneat_version": "..."}


def plan_sweep(
    experiments: Sequence[str], seeds: int, first_seed: int = 1, overrides: Sequence[str] = ()
) -> list[SweepTask]:
    """Every pair, configs loaded and validated up front so a bad one fails before any work."""
    if seeds < 1:
        raise ConfigError(f"--seeds: {seeds} must be at least 1")
    if first_seed < 0:
        raise ConfigError(f"--first-seed: {first_seed} must be 0 or more")
    if not experiments:
        raise ConfigError("no experiment given (see `rtneat list`)")
    if first_seed + seeds - 1 > MAX_COUNT:
        raise ConfigError(f"--first-seed: seeds up to {first_seed + seeds - 1} pass 2**62")
    tasks: dict[RunKey, SweepTask] = {}
    for name in experiments:
        config = load_experiment(name, list(overrides))
        if config.task.type == "game":
            raise ConfigError(
                f"{name}: task.type 'game' runs in real time with `rtneat game`; a sweep runs "
                "truth tables, vector agents and python tasks"
            )
        check_task(config)
        as_dict, digest = config.to_dict(), config.digest()
        for seed in range(first_seed, first_seed + seeds):
            task = SweepTask(config.experiment.name, seed, digest, as_dict)
            tasks.setdefault(task.key, task)  # the same experiment named twice runs once
    return list(tasks.values())


def execute_run(
    config: dict[str, Any], seed: int, expected_version: str | None = None
) -> RunOutcome:
    """Worker side: one standalone run, returned as plain data (no files written)."""
    if expected_version is not None and expected_version != __version__:
        raise SweepError(
            f"this worker has rtneat {__version__}, the sweep was started with {expected_version}"
        )
    run = run_experiment(config_from_dict(config), seed)
    return {
        "summary": asdict(run.summary()),
        "metrics": run.metrics,
        "rtneat_version": __version__,
    }


class SweepProgress(Protocol):
    def start(self, total: int, done: int, solved: int) -> None: ...

    def advance(self, solved: bool) -> None: ...

    def finish(self) -> None: ...


class SilentSweepProgress:
    def start(self, total: int, done: int, solved: int) -> None:
        pass

    def advance(self, solved: bool) -> None:
        pass

    def finish(self) -> None:
        pass


class Backend(Protocol):
    """Runs tasks somewhere and yields each (task, outcome or exception) as it finishes."""

    def __enter__(self) -> Backend: ...

    def __exit__(self, *exc: object) -> None: ...

    def results(self, tasks: Sequence[SweepTask]) -> Iterator[tuple[SweepTask, Any]]: ...


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def parent_alive(pid: int) -> bool:
    """Whether process `pid` still runs (a zombie, killed but not yet reaped, does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return True
    return state not in ("Z", "X")


def exit_with_parent(parent: int, every_s: float = 0.5) -> None:
    """Pool initializer: the worker ends itself once the sweep's process is gone.

    A SIGKILL or SIGTERM of the sweep runs no cleanup, and a forkserver worker's parent is the
    forkserver, not the sweep; so a daemon thread polls the sweep's pid. With the workers gone,
    the forkserver and the resource tracker see their pipes close and exit too.
    """

    def watch() -> None:
        while parent_alive(parent):
            time.sleep(every_s)
        os._exit(1)

    threading.Thread(target=watch, name="rtneat-parent-watch", daemon=True).start()


class LocalPool:
    """A process pool on this machine (forkserver where available, else spawn)."""

    def __init__(self, workers: int | None = None) -> None:
        if workers is not None and workers < 1:
            raise ConfigError(f"--workers: {workers} must be at least 1")
        self.workers = workers or default_workers()
        self.pool: ProcessPoolExecutor | None = None

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(self, *exc: object) -> None:
        if self.pool is not None:
            # An interrupted sweep must not wait for the runs still queued.
            self.pool.shutdown(wait=exc[0] is None, cancel_futures=True)

    def results(self, tasks: Sequence[SweepTask]) -> Iterator[tuple[SweepTask, Any]]:
        if not tasks:
            return
        methods = multiprocessing.get_all_start_methods()
        context = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
        self.pool = ProcessPoolExecutor(
            min(self.workers, len(tasks)),
            mp_context=context,
            initializer=exit_with_parent,
            initargs=(os.getpid(),),
        )
        futures: dict[Future[RunOutcome], SweepTask] = {
            self.pool.submit(execute_run, task.config, task.seed): task for task in tasks
        }
        for future in as_completed(futures):
            error = future.exception()
            if isinstance(error, BrokenProcessPool):
                raise SweepError(
                    "a worker process died (killed, or out of memory); the finished runs are "
                    "recorded: run the same command again to continue"
                )
            yield futures[future], error if error is not None else future.result()


@dataclass(frozen=True)
class SweepOutcome:
    db_path: Path
    total: int
    new: int
    skipped: int
    solved: int
    wall_s: float
    failures: list[str]

    def line(self) -> str:
        return (
            f"sweep: {self.total} runs recorded ({self.new} new, {self.skipped} already there), "
            f"{self.solved} solved, {self.wall_s:.1f} s -> {self.db_path}; "
            f"see `rtneat report {self.db_path.parent}`"
        )


def run_sweep(
    tasks: Sequence[SweepTask],
    out_dir: Path,
    backend: Backend | None = None,
    progress: SweepProgress | None = None,
) -> SweepOutcome:
    """Run the pairs not yet recorded in `out_dir/results.sqlite` and record each as it ends."""
    progress = progress or SilentSweepProgress()
    out_dir.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    with ResultsDB(out_dir / RESULTS_FILE) as db:
        recorded = db.recorded_keys()
        pending = [t for t in tasks if t.key not in recorded]
        solved = sum(recorded.get(t.key, False) for t in tasks)
        new, failures = 0, []
        if pending:
            with backend or LocalPool() as active:
                progress.start(len(tasks), len(tasks) - len(pending), solved)
                try:
                    for task, outcome in active.results(pending):
                        if isinstance(outcome, BaseException):
                            failures.append(f"{task.label}: {outcome}")
                            progress.advance(False)
                            continue
                        check_outcome(task, outcome)
                        summary = outcome["summary"]
                        new += db.record(
                            task.key,
                            task.config,
                            summary,
                            outcome["metrics"],
                            outcome["rtneat_version"],
                        )
                        progress.advance(bool(summary["solved"]))
                finally:
                    progress.finish()
        recorded = db.recorded_keys()
    if failures:
        raise SweepError(
            f"{len(failures)} of {len(pending)} runs failed (the others are recorded): "
            + "; ".join(failures[:3])
            + (" ..." if len(failures) > 3 else "")
        )
    return SweepOutcome(
        db_path=out_dir / RESULTS_FILE,
        total=sum(t.key in recorded for t in tasks),
        new=new,
        skipped=len(tasks) - len(pending),
        solved=sum(recorded.get(t.key, False) for t in tasks),
        wall_s=time.perf_counter() - started,
        failures=failures,
    )


def check_outcome(task: SweepTask, outcome: RunOutcome) -> None:
    """A worker's answer is for the task asked (guards against a mixed-up result)."""
    summary = outcome["summary"]
    if (summary["experiment"], summary["seed"]) != (task.experiment, task.seed):
        raise SweepError(
            f"a worker answered {summary['experiment']} seed {summary['seed']} for {task.label}"
        )
