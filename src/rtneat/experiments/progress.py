"""Progress bars on stderr (rich), for the command line and `rtneat.evolve(progress=True)`."""

from __future__ import annotations

from typing import Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

console = Console(stderr=True, emoji=False)  # a user's a:b:c is printed as it is


class Bar:
    """One transient rich progress bar on stderr: label, bar, done/total, a status, times."""

    def __init__(self) -> None:
        self.progress: Progress | None = None
        self.task: TaskID | None = None

    def _open(self, label: str, total: int, completed: int, status: str, **fields: Any) -> None:
        self.progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn(status),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=console,
            transient=True,
        )
        self.progress.start()
        self.task = self.progress.add_task(label, total=total, completed=completed, **fields)

    def _set(self, **changes: Any) -> None:
        if self.progress is not None and self.task is not None:
            self.progress.update(self.task, **changes)

    def finish(self) -> None:
        if self.progress is not None:
            self.progress.stop()
            self.progress = None


class ProgressReporter(Bar):
    """Progress over reproductions, with the best fitness so far."""

    def __init__(self, label: str, quiet: bool) -> None:
        super().__init__()
        self.label = label
        self.quiet = quiet

    def start(self, total: int, done: int) -> None:
        if not self.quiet:
            self._open(self.label, total, done, "best {task.fields[best]:.4f}", best=0.0)

    def update(self, done: int, best_fitness: float) -> None:
        self._set(completed=done, best=best_fitness)
