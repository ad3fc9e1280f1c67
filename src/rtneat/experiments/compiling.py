"""Compiling the core before a run, and saying so (issue 19: never silent).

numba compiles each function of the core on its first call and caches it on disk. `prepare`
makes a run's first call happen on a tiny run of the same kind, inside
`compile_cache.compile_notice`, so that whatever first compiles the core (the command line,
`rtneat.evolve`, `rtneat.run`) says so in one line on stderr and then how long it took, instead
of a progress bar that sits at zero.
`compile_kinds` (`rtneat compile`, `rtneat.compile()`) does it ahead of time.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable
from typing import Any

from rtneat.compile_cache import compile_notice
from rtneat.config import Config
from rtneat.errors import ConfigError

# Each kind of run a user can start, as the shipped experiment (and overrides) that stands for it.
KINDS: dict[str, tuple[str, dict[str, Any]]] = {
    "truth-table": ("xor3", {}),
    "generational": ("xor3", {"run.algorithm": "neat"}),
    "recurrent": ("xor3", {"network.mode": "recurrent"}),
    "schedules": ("xor3-combined-1", {}),
    "eda": ("xor3-eda-0-10", {}),
    "python": ("xor3", {"task.type": "python", "task.inputs": 3, "task.outputs": 1}),
    "vector-agents": ("vector-agents", {}),
    "gymnasium": ("gym-cartpole", {}),
    "gymnasium-realtime": ("gym-cartpole-realtime", {}),
    "game": ("game-circle-20", {}),
}

_PREPARED: set[tuple[str, ...]] = set()


def stderr_line(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def kind_of(config: Config) -> tuple[str, ...]:
    """What decides which compiled code a run of `config` calls."""
    task = config.task
    mode = task.mode if task.type == "gymnasium" else ""
    return (task.type, mode, config.network.mode, config.schedule.kind, config.run.algorithm)


def prepare(config: Config, say: Callable[[str], None] = stderr_line) -> None:
    """Compile (or load from the cache) what a run of `config` calls, once a process and kind;
    says so on `say` when it compiles."""
    kind = kind_of(config)
    if kind in _PREPARED:
        return
    with compile_notice(say):
        if config.task.type == "game":
            from rtneat.tasks.game import warm_up_game

            warm_up_game(config)
        else:
            from rtneat.experiments.runner import warm_up_core

            warm_up_core(config)
    _PREPARED.add(kind)


def compile_kinds(
    kinds: Iterable[str] | None = None, say: Callable[[str], None] = stderr_line
) -> list[str]:
    """Compile the core for `kinds` (names of `KINDS`; all by default) ahead of any run, so
    later runs of those kinds load it from the cache. The kinds compiled, in order."""
    from rtneat.experiments.registry import load_experiment

    chosen = list(KINDS) if kinds is None else list(kinds)
    unknown = [k for k in chosen if k not in KINDS]
    if unknown:
        raise ConfigError(
            f"compile: {unknown[0]!r} is not a kind of run; one of {', '.join(KINDS)}"
        )
    for kind in chosen:
        name, overrides = KINDS[kind]
        if kind.startswith("gymnasium"):
            try:
                import gymnasium  # noqa: F401
            except ImportError:
                say(f"{kind}: skipped (needs the gym extra: pip install 'rtneat[gym]')")
                continue
        say(f"{kind}: preparing ({name})")
        prepare(load_experiment(name, values=overrides), say)
    return chosen
