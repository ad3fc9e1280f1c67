"""Run directories: one writer at a time, no stale temp files, and `--overwrite` that destroys
nothing until the new run has something to show for itself.

A writer holds an exclusive `fcntl.flock` on `DIR/.lock` for as long as it writes (the lock
dies with the process, so a kill never leaves a stale one). Holding it, the writer removes the
temp files a killed writer left. Overwriting an earlier run writes the new one into a sibling
staging directory `.NAME.new-XXXX`; `commit()` swaps the two atomically (renameat2
RENAME_EXCHANGE on Linux, two renames elsewhere) and deletes the old run. Until then the earlier
run is untouched, and a failed or interrupted new run only ever removes its staging directory.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import fcntl
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType

from rtneat.errors import OutputError
from rtneat.io.jsonio import is_temp_name

LOCK_FILE = ".lock"
STAGING = ".new-"


def remove_stale_temps(directory: Path) -> list[Path]:
    """Delete the temp files of writes a kill interrupted (call with the lock held)."""
    removed = []
    for path in directory.iterdir():
        if is_temp_name(path.name) and path.is_file():
            path.unlink(missing_ok=True)
            removed.append(path)
    return removed


def make_directory(directory: Path) -> bool:
    """Create `directory` (and its parents); whether this call created it. Atomic: of two
    processes creating the same new directory, exactly one is told it created it."""
    try:
        directory.mkdir(parents=True)
    except FileExistsError:
        return False
    return True


@contextmanager
def locked(directory: Path, discard_on_failure: bool = False) -> Iterator[None]:
    """Hold the directory's write lock (creating the directory), or refuse in one line,
    touching nothing. With `discard_on_failure`, an exception (not Ctrl-C) removes the
    directory, only when this call created it and holds its lock."""
    created = make_directory(directory)
    fd = _acquire(directory)
    if fd is None:
        raise OutputError(
            f"{directory}: another rtneat process is writing this run directory "
            "(wait for it to finish, or choose another --out)"
        )
    try:
        remove_stale_temps(directory)
        yield
    except Exception:
        if created and discard_on_failure:
            shutil.rmtree(directory, ignore_errors=True)  # still locked: nobody else writes it
        raise
    finally:
        os.close(fd)


def _acquire(directory: Path) -> int | None:
    fd = os.open(directory / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    return fd


def exchange(a: Path, b: Path) -> None:
    """Swap two directories atomically where the kernel can (Linux renameat2), else by renames."""
    libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
    renameat2 = getattr(libc, "renameat2", None)
    if renameat2 is not None:
        at_fdcwd, rename_exchange = -100, 2
        if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
            return
    aside = b.with_name(f"{b.name}.old-{os.getpid()}")
    os.rename(b, aside)
    os.rename(a, b)
    os.rename(aside, a)


class RunDirectory:
    """Where a new run writes: `target` itself, or a staging sibling when it replaces a run.

    `existing` names the files that make `target` hold a run; without `overwrite` such a
    directory is refused (checked under the lock, so two runs never both pass the check).
    """

    def __init__(self, target: Path, existing: Iterable[str], overwrite: bool, hint: str) -> None:
        self.target = target
        self.run_files = tuple(existing)
        self.overwrite = overwrite
        self.hint = hint
        self.created = False
        self.staging: Path | None = None
        self._locks: list[int] = []

    @property
    def working(self) -> Path:
        return self.staging or self.target

    def __enter__(self) -> RunDirectory:
        self.created = make_directory(self.target)
        try:
            self._lock(self.target)
            remove_stale_temps(self.target)
            self._remove_stale_staging()
            held = [f for f in self.run_files if (self.target / f).exists()]
            if held and not self.overwrite:
                raise OutputError(
                    f"{self.target} already holds a run ({', '.join(held)}); {self.hint}"
                )
            if held:
                self.staging = Path(
                    tempfile.mkdtemp(dir=self.target.parent, prefix=f".{self.target.name}{STAGING}")
                )
                self._lock(self.staging)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def _lock(self, directory: Path) -> None:
        fd = _acquire(directory)
        if fd is None:
            raise OutputError(
                f"{directory}: another rtneat process is writing this run directory "
                "(wait for it to finish, or choose another --out)"
            )
        self._locks.append(fd)

    def _remove_stale_staging(self) -> None:
        """Staging directories of overwrites a kill interrupted (nobody holds their lock)."""
        for path in self.target.parent.glob(f".{self.target.name}{STAGING}*"):
            fd = _acquire(path) if path.is_dir() else None
            if fd is not None:
                shutil.rmtree(path, ignore_errors=True)
                os.close(fd)

    def commit(self) -> Path:
        """Put the staged run in place of the earlier one (idempotent); returns `target`."""
        if self.staging is not None:
            staging, self.staging = self.staging, None
            exchange(staging, self.target)
            shutil.rmtree(staging, ignore_errors=True)  # now the earlier run
        return self.target

    def discard(self) -> None:
        """Forget the new run: remove the staging directory, or a target this run created and
        holds the lock of (a run refused the lock never gets here: `__enter__` raised)."""
        if self.staging is not None:
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging = None
        elif self.created and self._locks:
            shutil.rmtree(self.target, ignore_errors=True)

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self.staging is not None:  # never committed: the earlier run stays as it was
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging = None
        for fd in self._locks:
            os.close(fd)
        self._locks = []


def _name_max(directory: Path) -> int:
    try:
        return os.pathconf(directory, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def _existing_ancestor(path: Path) -> Path:
    probe = path.absolute()
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    return probe


def check_output_dir(path: Path, option: str) -> None:
    """Refuse, before any work, an output directory that cannot be created or written."""
    limit = _name_max(_existing_ancestor(path.parent))
    for part in path.parts:
        if len(os.fsencode(part)) > limit:
            raise OutputError(f"{option} {path}: a name is longer than {limit} bytes")
    if path.exists() and not path.is_dir():
        raise OutputError(f"{option} {path}: exists and is not a directory")
    base = _existing_ancestor(path)
    if not base.is_dir():
        raise OutputError(f"{option} {path}: {base} is not a directory")
    if not os.access(base, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {path}: {base} is not writable")


def check_output_file(path: Path, option: str, suffix: str) -> None:
    """Refuse, before any work, an output file of the wrong kind or in a missing directory."""
    if path.suffix.lower() != suffix:
        raise OutputError(f"{option} {path}: must end in {suffix}")
    if path.is_dir():
        raise OutputError(f"{option} {path}: is a directory")
    parent = path.absolute().parent
    if not parent.is_dir():
        raise OutputError(f"{option} {path}: no directory {parent}")
    if len(os.fsencode(path.name)) > _name_max(parent):
        raise OutputError(f"{option} {path}: the name is longer than {_name_max(parent)} bytes")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {path}: {parent} is not writable")
