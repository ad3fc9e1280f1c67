"""Ctrl-C between steps: a loop that calls compiled code defers SIGINT and polls for it.

A KeyboardInterrupt raised while numba unboxes an argument surfaces as another error (an
AttributeError from a Generator's `ctypes`, say), and one raised inside a replacement would
leave it half done; so loops over compiled steps (runs, game ticks) stop only between them.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager


@contextmanager
def interrupt_between_steps() -> Iterator[Callable[[], bool]]:
    """Defer SIGINT: the loop polls the returned callable and stops at a consistent state.

    A checkpoint written after Ctrl-C then holds a whole number of replacements, so a resumed
    run continues exactly. Outside the main thread (no signal handlers there) it never fires.
    """
    if threading.current_thread() is not threading.main_thread():
        yield lambda: False
        return
    pending: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: pending.append(signum))
    try:
        yield lambda: bool(pending)
    finally:
        signal.signal(signal.SIGINT, previous)
