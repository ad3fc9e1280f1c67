"""A sweep's runs on an existing Dask cluster (`rtneat sweep ... --scheduler tcp://HOST:PORT`).

Dask is optional (`pip install 'rtneat[dask]'`) and imported only here, only when a scheduler is
given. Each run is one task carrying its config as a dict; results stream back as they finish and
the submitting process records them. A worker that dies mid-run has its task rerun elsewhere by
the scheduler; a task that raises is retried `retries` times.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any
from urllib.parse import urlsplit

from rtneat.errors import ConfigError
from rtneat.sweeps.sweep import SweepError, SweepTask, execute_run
from rtneat.version import __version__

INSTALL_HINT = "install it with `pip install 'rtneat[dask]'`"


def worker_version() -> str:
    """Runs on each Dask worker: the rtneat it imports."""
    import rtneat

    return rtneat.__version__


def _import_client() -> Any:
    try:
        from distributed import Client
    except ImportError:
        raise SweepError(f"--scheduler needs Dask's distributed package; {INSTALL_HINT}") from None
    return Client


def check_worker_versions(client: Any, expected: str = __version__) -> dict[str, str]:
    """Every connected worker's rtneat version, or SweepError naming those that differ."""
    answers = client.run(worker_version, on_error="return")
    broken = {addr: a for addr, a in answers.items() if isinstance(a, BaseException)}
    if broken:
        addr, error = next(iter(broken.items()))
        raise SweepError(
            f"Dask worker {addr} cannot run rtneat ({error}); "
            f"install rtneat {expected} on every worker (or set PYTHONPATH for them)"
        )
    wrong = {addr: v for addr, v in answers.items() if v != expected}
    if wrong:
        listed = ", ".join(f"{addr} has {v}" for addr, v in sorted(wrong.items()))
        raise SweepError(
            f"rtneat version mismatch: this client has {expected}, but Dask worker {listed}; "
            "install the same rtneat on the client and every worker"
        )
    return answers


def check_address(address: str) -> str:
    """`address` if it reads as SCHEME://HOST:PORT or HOST:PORT, else ConfigError."""
    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    try:
        port = parts.port
    except ValueError:
        port = None
    if not parts.hostname or port is None:
        raise ConfigError(f"--scheduler: {address!r} is not an address like tcp://HOST:PORT")
    return address


def task_key(task: SweepTask) -> str:
    """A stable Dask key: a resumed sweep re-attaches to a run still held by the scheduler."""
    experiment, seed, config_hash = task.key
    return f"rtneat-run-{experiment}-seed{seed}-{config_hash}"


class DaskCluster:
    """Submits a sweep's runs to the Dask scheduler at `address` (a `Backend` for run_sweep)."""

    def __init__(
        self,
        address: str,
        retries: int = 3,
        connect_timeout: float = 10.0,
        worker_timeout: float = 60.0,
    ) -> None:
        self.address = check_address(address)
        self.retries = retries
        self.connect_timeout = connect_timeout
        self.worker_timeout = worker_timeout
        self.client: Any = None

    def __enter__(self) -> DaskCluster:
        client_class = _import_client()
        try:
            self.client = client_class(
                self.address, timeout=self.connect_timeout, set_as_default=False
            )
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"cannot reach the Dask scheduler at {self.address}: {exc}") from None
        try:
            self.client.wait_for_workers(1, timeout=self.worker_timeout)
        except TimeoutError:
            self.client.close()
            raise SweepError(
                f"no Dask worker joined {self.address} within {self.worker_timeout:.0f} s; "
                f"start one with `dask worker {self.address}`"
            ) from None
        try:
            check_worker_versions(self.client)
        except BaseException:
            self.client.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        if self.client is not None:
            self.client.close()  # releases (and so cancels) every future still pending
            self.client = None

    def results(self, tasks: Sequence[SweepTask]) -> Iterator[tuple[SweepTask, Any]]:
        from distributed import as_completed

        futures = {
            self.client.submit(
                execute_run,
                task.config,
                task.seed,
                __version__,  # a worker that joins later with another version refuses the task
                key=task_key(task),
                retries=self.retries,
                pure=False,
            ): task
            for task in tasks
        }
        for future in as_completed(futures, loop=self.client.loop):
            task = futures[future]
            try:
                outcome: Any = future.result()
            except SweepError as exc:  # a worker of another version: stop the whole sweep
                raise SweepError(f"{task.label}: {exc}") from None
            except Exception as exc:
                outcome = exc
            future.release()
            yield task, outcome
