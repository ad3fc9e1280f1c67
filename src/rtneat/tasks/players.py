"""Who plays a Gymnasium task's episodes: this process, worker processes, or a Dask cluster.

A job (`Episodes`) is one network, as its two code arrays, and the seeds of the episodes it
plays; its result is their returns and the env steps taken. A job's result depends on nothing
but the job (an episode is `reset(seed=s)`, the network starts from zero state), so the same
jobs give the same results wherever they are played, in any order, however often: a job lost
with a worker that died is simply played again.

- `HerePlayers`: in this process, one job after another (`evaluation.workers = 1`);
- `PoolPlayers`: `evaluation.workers` processes of this machine, each keeping its envs;
- `DaskPlayers`: the workers of the Dask scheduler at `evaluation.scheduler` (the sweep's).
"""

from __future__ import annotations

import json
import multiprocessing
from collections.abc import Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from rtneat.errors import RtneatError
from rtneat.tasks.gym import ActionMap, EnvBatch, play_episodes

Played = tuple[NDArray[np.float64], int]  # the returns of a job's episodes, and its env steps
RETRIES = 3  # times a job is played again after its worker died, before the run stops
CONNECT_S = 10.0  # how long a Dask scheduler may take to answer


class WorkerError(RtneatError):
    """The workers could not play a batch (they died again and again, or the cluster is gone)."""


@dataclass(frozen=True)
class Episodes:
    """One network's episodes: what a worker needs to play them, and nothing of the run."""

    env_id: str
    env_kwargs: Mapping[str, Any]
    actions: ActionMap
    recurrent: bool
    ints: NDArray[np.int64]
    floats: NDArray[np.float64]
    seeds: NDArray[np.int64]


_BATCHES: dict[tuple[str, str, int], EnvBatch] = {}  # this process's envs, kept between jobs


def play(job: Episodes) -> Played:
    """Play a job in this process (a worker's, or the run's own)."""
    from rtneat.network.network import Network

    key = (job.env_id, json.dumps(job.env_kwargs, sort_keys=True, default=str), len(job.seeds))
    batch = _BATCHES.get(key)
    if batch is None:
        batch = _BATCHES[key] = EnvBatch(job.env_id, job.env_kwargs, len(job.seeds), job.actions)
    network = Network._trusted(job.ints, job.floats, job.recurrent)
    return play_episodes(batch, network.activate, job.seeds)


class Players(Protocol):
    def play(self, jobs: Sequence[Episodes]) -> list[Played]:
        """The results of `jobs`, in their order."""
        ...

    def close(self) -> None: ...


class HerePlayers:
    """Every job in this process, in order."""

    def play(self, jobs: Sequence[Episodes]) -> list[Played]:
        return [play(job) for job in jobs]

    def close(self) -> None:
        pass


def _warm(_: int) -> int:
    """A worker's first task: load the compiled network code (from the cache the run filled)."""
    from rtneat.network.network import Network  # noqa: F401

    return 0


class PoolPlayers:
    """`workers` processes of this machine (started by "spawn": a worker shares nothing with
    the run but its jobs); a pool that broke (a worker was killed) is replaced and the jobs it
    had not finished are played again."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.pool: ProcessPoolExecutor | None = None

    def _pool(self) -> ProcessPoolExecutor:
        if self.pool is None:
            context = multiprocessing.get_context("spawn")
            self.pool = ProcessPoolExecutor(self.workers, mp_context=context)
            list(self.pool.map(_warm, range(self.workers)))
        return self.pool

    def play(self, jobs: Sequence[Episodes]) -> list[Played]:
        results: list[Played | None] = [None] * len(jobs)
        for attempt in range(RETRIES + 1):
            pending = [i for i, r in enumerate(results) if r is None]
            if not pending:
                break
            try:
                pool = self._pool()
                futures: dict[int, Future[Played]] = {
                    i: pool.submit(play, jobs[i]) for i in pending
                }
                for i, future in futures.items():
                    results[i] = future.result()
            except BrokenProcessPool:
                for i, future in futures.items():  # keep what finished before the pool broke
                    if results[i] is None and future.done() and future.exception() is None:
                        results[i] = future.result()
                self._discard()
                if attempt == RETRIES:
                    raise WorkerError(
                        f"evaluation.workers: the worker processes died {RETRIES + 1} times "
                        "playing one batch (out of memory? killed?)"
                    ) from None
        return [r for r in results if r is not None]

    def _discard(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=False, cancel_futures=True)
            self.pool = None

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None


class DaskPlayers:
    """The workers of a Dask cluster; the scheduler plays again what a dead worker held."""

    def __init__(self, address: str) -> None:
        try:
            from distributed import Client
        except ImportError:
            from rtneat.errors import ConfigError

            raise ConfigError(
                f'evaluation.scheduler: {address!r} needs Dask: pip install "rtneat[dask]"'
            ) from None
        try:
            self.client = Client(address, timeout=CONNECT_S)
        except OSError as exc:
            raise WorkerError(
                f"evaluation.scheduler: cannot reach the Dask scheduler at {address} ({exc})"
            ) from None

    def play(self, jobs: Sequence[Episodes]) -> list[Played]:
        try:
            futures = self.client.map(play, list(jobs), pure=False)
            return list(self.client.gather(futures))
        except (OSError, TimeoutError) as exc:
            raise WorkerError(f"evaluation.scheduler: the Dask cluster went away ({exc})") from None
        except Exception as exc:  # KilledWorker: a job killed its workers again and again
            if type(exc).__name__ != "KilledWorker":
                raise
            raise WorkerError(f"evaluation.scheduler: {exc}") from None

    def close(self) -> None:
        self.client.close()


def players_for(workers: int, scheduler: str) -> Players:
    """The players `evaluation.workers` and `evaluation.scheduler` ask for."""
    if scheduler:
        return DaskPlayers(scheduler)
    return PoolPlayers(workers) if workers > 1 else HerePlayers()
