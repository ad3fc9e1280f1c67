"""rtneat: real-time NEAT (rtNEAT) neuroevolution.

The public API (README "Use it from Python"):

- `load_config(name_or_path, overrides=None) -> Config`
- `evolve(config, fitness, *, seed=0, out=None, progress=True) -> Result`: steady state
- `run(config, *, seed=0, out=None) -> Result`: the config's own task, as `rtneat run`
- `resume(out, fitness=None, *, reproductions=None) -> Result`: continue a run, as `rtneat resume`
- `Population(config, *, seed=0)`: real time, for a world of one's own
- `compile(kinds=None)`: compile the core ahead of time (`rtneat compile`)
- `Genome`, `Network`, `Task`, `Replacement`, and the errors a user can act on.

Names load on first use, so `import rtneat` (and the `rtneat` command) stays quick.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from rtneat.version import __version__

_EXPORTS = {
    "load_config": "rtneat.experiments.api",
    "evolve": "rtneat.experiments.api",
    "run": "rtneat.experiments.api",
    "compile": "rtneat.experiments.api",
    "resume": "rtneat.experiments.api",
    "Result": "rtneat.experiments.api",
    "Population": "rtneat.tasks.realtime",
    "Replacement": "rtneat.tasks.realtime",
    "Task": "rtneat.tasks.python",
    "Genome": "rtneat.io.jsonio",
    "Network": "rtneat.network.network",
    "Config": "rtneat.config",
    "RtneatError": "rtneat.errors",
    "ConfigError": "rtneat.errors",
    "ConfigWarning": "rtneat.errors",
    "FitnessError": "rtneat.errors",
    "CheckpointError": "rtneat.errors",
    "InvalidGenomeError": "rtneat.errors",
    "OutputError": "rtneat.errors",
}

__all__ = [
    "CheckpointError",
    "Config",
    "ConfigError",
    "ConfigWarning",
    "FitnessError",
    "Genome",
    "InvalidGenomeError",
    "Network",
    "OutputError",
    "Population",
    "Replacement",
    "Result",
    "RtneatError",
    "Task",
    "__version__",
    "compile",
    "evolve",
    "load_config",
    "resume",
    "run",
]

if TYPE_CHECKING:
    from rtneat.config import Config
    from rtneat.errors import (
        CheckpointError,
        ConfigError,
        ConfigWarning,
        FitnessError,
        InvalidGenomeError,
        OutputError,
        RtneatError,
    )
    from rtneat.experiments.api import Result, compile, evolve, load_config, resume, run
    from rtneat.io.jsonio import Genome
    from rtneat.network.network import Network
    from rtneat.tasks.python import Task
    from rtneat.tasks.realtime import Population, Replacement


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'rtneat' has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
