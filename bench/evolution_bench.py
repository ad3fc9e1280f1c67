"""Evolution benchmarks: rtNEAT replacement cost against |P|, and XOR3 against neat-python.

- Replacement cost: one replacement with the child's scoring, on the compiled core, of XOR3 at
  |P| = 50 and |P| = 5,000 (`Run.advance` over many, after warming up); re-speciation every K
  replacements with K = 5 at |P| = 50 (the config) and K scaled with |P| (same re-speciations
  per agent turnover) at 5,000.
- XOR3 marginal cost: the slope of wall time between a 1,000- and a 6,000-reproduction run
  (|P| = 50, stop fitness unreachable, run directory and checkpoints written), against neat-python 2.0's own generational NEAT on XOR3
  (pop 50), slope between 20 and 120 generations, per evaluation.
"""

from __future__ import annotations

import importlib.util
import tempfile
import time
from pathlib import Path

from rtneat.config import Config
from rtneat.experiments.registry import load_experiment
from rtneat.experiments.runner import Run, run_experiment, warm_up_core
from rtneat.jit import jit_enabled


def _xor3_config(size: int, reproductions: int, respeciate_every: int | None = None) -> Config:
    overrides = [
        "run.stop_fitness=2",
        f"run.reproductions={reproductions}",
        f"population.size={size}",
        f"population.min_lifetime={12.0 * size / 50}",  # eq. 11 with n = 1, as xor3.toml
    ]
    if respeciate_every is not None:
        overrides.append(f"speciation.respeciate_every={respeciate_every}")
    return load_experiment("xor3", overrides)


def replacement_seconds(
    size: int, replacements: int, respeciate_every: int, seed: int = 1
) -> float:
    """Mean seconds of one replacement with the child's scoring at |P| = size, on the core:
    the marginal cost of `Run.advance` over `replacements` more, after a warm-up (its Python
    edge, one compiled call per 250 replacements, is included)."""
    run = Run(_xor3_config(size, 10**9, respeciate_every), seed, None)
    warm = max(respeciate_every, 50)
    run.advance(warm)
    start = time.perf_counter()
    run.advance(warm + replacements)
    took = time.perf_counter() - start
    if run.reproductions != warm + replacements:
        raise RuntimeError(f"the run stopped at {run.reproductions} reproductions")
    return took / replacements


def xor3_run_seconds(reproductions: int, seed: int) -> float:
    """A whole run as `rtneat run` makes it, its run directory written (a checkpoint every
    `checkpoint_every` = 1,000 reproductions, metrics, the best genome, the plot), so the
    slope includes each reproduction's share of the checkpoints."""
    config = _xor3_config(50, reproductions)
    with tempfile.TemporaryDirectory(prefix="rtneat-bench-") as tmp:
        start = time.perf_counter()
        run_experiment(config, seed, Path(tmp) / "run")
        return time.perf_counter() - start


def xor3_marginal_seconds(repeats: int, seeds: tuple[int, ...] = (1, 2, 3)) -> float:
    """Median over seeds of the best-of slope (6,000 − 1,000 reproductions) / 5,000."""
    slopes = []
    for seed in seeds:
        short = min(xor3_run_seconds(1_000, seed) for _ in range(repeats))
        long = min(xor3_run_seconds(6_000, seed) for _ in range(repeats))
        slopes.append((long - short) / 5_000)
    return sorted(slopes)[len(slopes) // 2]


def neat_python_marginal_seconds(repeats: int, seeds: tuple[int, ...] = (1, 2, 3)) -> float | None:
    """neat-python 2.0 on XOR3 (pop 50): slope between 20 and 120 generations, per evaluation."""
    if importlib.util.find_spec("neat") is None:  # the `bench` extra
        return None
    from neat_python_baseline import POPULATION, run_generations

    slopes = []
    for seed in seeds:
        short = min(run_generations(20, seed) for _ in range(repeats))
        long = min(run_generations(120, seed) for _ in range(repeats))
        slopes.append((long - short) / (100 * POPULATION))
    return sorted(slopes)[len(slopes) // 2]


def ensure_compiled() -> bool:
    """Compile (or load) the core's steady-state path, so that no figure includes the JIT (the
    network kernels compile on their first call, which the benchmarks' warm-up rounds make);
    True if the core is compiled."""
    warm_up_core(load_experiment("xor3"))
    return jit_enabled()
